#include "src/kernels/fps.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::fps_skipped;
using pointops::kLanes;
using pointops::round_up;
using pointops::sq_dist;

struct Best {
  float v;
  int i;
};

// Updates temp[b..e) with the distance to (px,py,pz) and returns the first maximum.
// b and e are multiples of 16; padding points have temp -1 and never win over real points
// (they come last in every lane and carry larger indices).
inline Best update_range(const float* X, const float* Y, const float* Z, float* T, int b, int e,
                         float px, float py, float pz) {
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const Packet vx = pset1<Packet>(px), vy = pset1<Packet>(py), vz = pset1<Packet>(pz);
  Packet best = pset1<Packet>(-std::numeric_limits<float>::infinity());
  Packet bidx = pset1<Packet>(0.f);
  Packet idx = pointops::lane_indices(b);
  const Packet step = pset1<Packet>(float(kP));
  for (int i = b; i < e; i += kP) {
    const Packet d = pointops::sq_norm_p(psub(pload<Packet>(X + i), vx), psub(pload<Packet>(Y + i), vy),
                                         psub(pload<Packet>(Z + i), vz));
    const Packet t = pmin(pload<Packet>(T + i), d);  // skipped points stay -1
    pstore(T + i, t);
    pointops::max_step(t, idx, best, bidx);
    idx = padd(idx, step);
  }
  Best r;
  pointops::first_max(best, bidx, &r.v, &r.i);
  return r;
}


// SoA planes (64-byte aligned inside scratch), padded to 16 with skipped points.
void init_planes(const float* xyz, int stride, int n, float* scratch, float*& X, float*& Y, float*& Z,
                 float*& T) {
  if (n > pointops::kMaxPacketIndex)  // lane indices are floats (point_common.h)
    throw std::length_error("furthest_point_sample: " + std::to_string(n) + " points, at most 2^24");
  const int np = round_up(n, kLanes);
  float* base = pointops::align64(scratch);
  X = base, Y = X + np, Z = Y + np, T = Z + np;
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    X[i] = p[0];
    Y[i] = p[1];
    Z[i] = p[2];
    T[i] = fps_skipped(p[0], p[1], p[2]) ? -1.f : 1e10f;
  }
  for (int i = n; i < np; ++i) X[i] = Y[i] = Z[i] = 0.f, T[i] = -1.f;
}

}  // namespace

// Planes X, Y, Z, T (+ alignment slack), then two rows of per-thread maxima.
size_t fps_scratch_floats(int n, int threads) {
  return size_t(4) * round_up(std::max(n, 1), kLanes) + kLanes +
         size_t(2) * std::max(threads, 1) * sizeof(Best) / sizeof(float);
}

void furthest_point_sample_publish(const float* xyz, int stride, int n, int npoint, int32_t* out,
                                   float* scratch, std::atomic<int>* progress, int every) {
  if (npoint <= 0) return;
  float *X, *Y, *Z, *T;
  init_planes(xyz, stride, n, scratch, X, Y, Z, T);
  const int np = round_up(n, kLanes);
  out[0] = 0;
  int old = 0;
  for (int j = 1; j < npoint; ++j) {
    if (progress && j % every == 0) progress->store(j, std::memory_order_release);
    old = update_range(X, Y, Z, T, 0, np, X[old], Y[old], Z[old]).i;
    out[j] = old;
  }
  if (progress) progress->store(npoint, std::memory_order_release);
}

void furthest_point_sample(const float* xyz, int stride, int n, int npoint, int32_t* out,
                           float* scratch, int threads) {
  if (npoint <= 0) return;
  const int np = round_up(n, kLanes);
  float *X, *Y, *Z, *T;
  init_planes(xyz, stride, n, scratch, X, Y, Z, T);
  out[0] = 0;
  if (npoint == 1) return;

  // A barrier per selected point costs ~1 us: only worth it for large sets.
  int nt = std::max(1, threads);
  if (np < 8192) nt = 1;
  if (nt == 1) {
    int old = 0;
    for (int j = 1; j < npoint; ++j) {
      old = update_range(X, Y, Z, T, 0, np, X[old], Y[old], Z[old]).i;
      out[j] = old;
    }
    return;
  }
  // slots[row * nt + t], row = j & 1: thread t's maximum for the j-th selection. Bytes copied in
  // and out (the scratch holds floats).
  unsigned char* slots = reinterpret_cast<unsigned char*>(T + np);
  auto put = [&](int row, int t, const Best& r) { std::memcpy(slots + (size_t(row) * nt + t) * sizeof(Best), &r, sizeof r); };
  auto get = [&](int row, int t) {
    Best r;
    std::memcpy(&r, slots + (size_t(row) * nt + t) * sizeof(Best), sizeof r);
    return r;
  };
  kern::parallel(nt, [&](int t, int team) {
    const int chunk = round_up((np + team - 1) / team, kLanes);
    const int b = std::min(np, t * chunk), e = std::min(np, b + chunk);
    int old = 0;
    for (int j = 1; j < npoint; ++j) {
      Best r = b < e ? update_range(X, Y, Z, T, b, e, X[old], Y[old], Z[old])
                     : Best{-std::numeric_limits<float>::infinity(), 0};
      put(j & 1, t, r);
      kern::barrier();
      // Every thread reduces the same slots in the same order: ranges are in index order,
      // so a later range wins only with a strictly larger value.
      Best w = get(j & 1, 0);
      for (int k = 1; k < team; ++k) {
        const Best c = get(j & 1, k);
        if (c.v > w.v) w = c;
      }
      old = w.i;
      if (t == 0) out[j] = old;
    }
  });
}

void furthest_point_sample_naive(const float* xyz, int stride, int n, int npoint, int32_t* out) {
  if (npoint <= 0) return;
  std::vector<float> temp(n);
  std::vector<char> active(n);
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    active[i] = !fps_skipped(p[0], p[1], p[2]);
    temp[i] = 1e10f;
  }
  out[0] = 0;
  int old = 0;
  for (int j = 1; j < npoint; ++j) {
    const float* q = xyz + int64_t(old) * stride;
    float best = -std::numeric_limits<float>::infinity();
    int besti = 0;
    for (int i = 0; i < n; ++i) {
      const float* p = xyz + int64_t(i) * stride;
      float c = -1.f;
      if (active[i]) {
        temp[i] = std::min(sq_dist(q[0], q[1], q[2], p[0], p[1], p[2]), temp[i]);
        c = temp[i];
      }
      if (c > best) best = c, besti = i;
    }
    old = besti;
    out[j] = old;
  }
}

}  // namespace mmism
