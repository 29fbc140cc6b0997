// Pieces shared by the point ops of the 3D branch (FPS, ball query, three-NN, shared MLP,
// set abstraction, semantic fusion). The float32 squared distance of docs/model.md §8.5,
// ((dx*dx + dy*dy) + dz*dz) as separate multiplies and adds (never fused: these kernels are
// compiled with -ffp-contract=off, src/kernels/CMakeLists.txt), is written here once, scalar and
// on one Eigen packet (16 lanes on AVX-512, 8 on AVX2, 4 on NEON/SSE), and everything that needs
// it calls these. Kernel .cpp files only (Eigen's packet math is an implementation detail).
#pragma once
#include <cstdint>

// GCC 12 flags uninitialised lanes inside Eigen's AVX-512 packet intrinsics (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>

#include "src/runtime/parallel.h"

namespace mmism {
namespace pointops {

// SoA planes are padded to 16 floats: a whole number of packets on every ISA.
constexpr int kLanes = 16;

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacket = Eigen::internal::packet_traits<float>::size;
static_assert(kLanes % kPacket == 0, "the padding must hold whole packets");

// n rounded up to a multiple of m (m > 0, n >= 0).
inline int round_up(int n, int m) { return (n + m - 1) / m * m; }

// The first 64-byte boundary at or after p (scratch buffers carry 16 floats of slack for it).
inline float* align64(float* p) {
  return reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(p) + 63) & ~uintptr_t(63));
}
inline const float* align64(const float* p) {
  return reinterpret_cast<const float*>((reinterpret_cast<uintptr_t>(p) + 63) & ~uintptr_t(63));
}

// (dx*dx + dy*dy) + dz*dz in float32, in that order, no fused multiply-add (§8.5).
inline float sq_norm(float dx, float dy, float dz) {
  float s = dx * dx;
  s = s + dy * dy;
  s = s + dz * dz;
  return s;
}

// Squared distance between a and b (the sign of each difference does not change its square).
inline float sq_dist(float ax, float ay, float az, float bx, float by, float bz) {
  return sq_norm(ax - bx, ay - by, az - bz);
}

// FPS never selects or updates a point whose float32 x*x + y*y + z*z is <= 0.001 compared in
// double, so float(1e-3) itself is kept (§8.5, VoteNet's furthest_point_sampling).
inline bool fps_skipped(float x, float y, float z) { return double(sq_norm(x, y, z)) <= 1e-3; }

// sq_norm on every lane: separate multiply and add instructions, the same rounding.
inline Packet sq_norm_p(const Packet& dx, const Packet& dy, const Packet& dz) {
  using namespace Eigen::internal;
  Packet s = pmul(dx, dx);
  s = padd(s, pmul(dy, dy));
  s = padd(s, pmul(dz, dz));
  return s;
}

// base, base + 1, ...: the indices of the lanes of a packet of points starting at `base`, as
// floats (exact below 2^24 points, which max_point_index() guards).
inline Packet lane_indices(int base) {
  using namespace Eigen::internal;
  return padd(pset1<Packet>(float(base)), plset<Packet>(0.f));
}
constexpr int kMaxPacketIndex = 1 << 24;

// 2^l on lane l: predux(pand(mask, lane_bits())) is the bit mask of a comparison's true lanes
// (a sum of distinct powers of two below 2^16, exact in float).
inline Packet lane_bits() {
  using namespace Eigen::internal;
  alignas(64) float b[kPacket];
  for (int l = 0; l < kPacket; ++l) b[l] = float(1u << l);
  return pload<Packet>(b);
}

// Reduces per-lane running maxima (value, float index) to the overall maximum and the lowest
// index among the lanes that hold it.
inline void first_max(const Packet& value, const Packet& index, float* max_value, int* max_index) {
  using namespace Eigen::internal;
  const float m = predux_max(value);
  const Packet ties = pcmp_eq(value, pset1<Packet>(m));
  *max_value = m;
  *max_index = int(predux_min(pselect(ties, index, pset1<Packet>(float(kMaxPacketIndex)))));
}

// Lane-wise a > b ? a : b with the lane's index: the running argmax step (ties keep the
// earlier, lower index).
inline void max_step(const Packet& t, const Packet& idx, Packet& best, Packet& best_idx) {
  using namespace Eigen::internal;
  const Packet gt = pcmp_lt(best, t);
  best = pselect(gt, t, best);
  best_idx = pselect(gt, idx, best_idx);
}

// Asks for the n floats at p in cache (a hint; no effect on results).
inline void prefetch(const float* p, int n) {
  for (int i = 0; i < n; i += 16) __builtin_prefetch(p + i, 0, 3);
}

// A spin-wait hint to the core (pause on x86, yield on ARM); nothing elsewhere.
inline void spin_pause() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

}  // namespace pointops
}  // namespace mmism
