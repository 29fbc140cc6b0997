// Pieces shared by the point ops of the 3D branch (FPS, ball query, three-NN, shared MLP,
// set abstraction, semantic fusion). The float32 squared distance of docs/model.md §8.5,
// ((dx*dx + dy*dy) + dz*dz) as separate multiplies and adds (never fused; the project also
// builds with -ffp-contract=off), is written here once, scalar and 16-lane, and everything
// that needs it calls these.
//
// Include from .cpp files only: the AVX-512 block below silences a GCC false positive for the
// rest of the translation unit.
#pragma once
#include <cstdint>

#ifdef __AVX512F__
// GCC 12 flags the undefined-vector idiom inside its own AVX-512 headers (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#endif

#include "src/runtime/parallel.h"

namespace mmism {
namespace pointops {

constexpr int kLanes = 16;  // floats per AVX-512 vector; SoA planes are padded to this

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

// This thread's number and its team's size inside a parallel region (0 and 1 without OpenMP).
using kern::team_size;
using kern::thread_index;

#ifdef __AVX512F__
// 16 lanes of sq_norm: separate multiply and add instructions, the same rounding.
inline __m512 sq_norm16(__m512 dx, __m512 dy, __m512 dz) {
  __m512 s = _mm512_mul_ps(dx, dx);
  s = _mm512_add_ps(s, _mm512_mul_ps(dy, dy));
  s = _mm512_add_ps(s, _mm512_mul_ps(dz, dz));
  return s;
}

// 0, 1, ..., 15 plus `base`: the indices of the lanes of a 16-point block starting at `base`.
inline __m512i lane_indices(int base) {
  return _mm512_add_epi32(_mm512_set1_epi32(base),
                          _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
}

// Reduces per-lane running maxima (value, index) to the overall maximum and the lowest index
// among the lanes that hold it.
inline void first_max16(__m512 value, __m512i index, float* max_value, int* max_index) {
  const float m = _mm512_reduce_max_ps(value);
  const __mmask16 eq = _mm512_cmp_ps_mask(value, _mm512_set1_ps(m), _CMP_EQ_OQ);
  *max_value = m;
  *max_index = _mm512_mask_reduce_min_epi32(eq, index);
}
#endif

}  // namespace pointops
}  // namespace mmism
