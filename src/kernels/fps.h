// Furthest point sampling with the exact semantics of docs/model.md §8.5 / point_ops.py:
// first index 0; running minimum of d2 = ((dx*dx + dy*dy) + dz*dz) in float32 (no FMA),
// initialised to 1e10; points whose float32 (x*x + y*y) + z*z <= 0.001 (compared in double)
// are never updated or selected (value -1 in the argmax); next = argmax, ties -> lowest index.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace mmism {

// Floats of scratch the samplers below need for n points and up to `threads` threads.
size_t fps_scratch_floats(int n, int threads);

// xyz: n points, 3 floats each at xyz + i*stride. Writes npoint indices (npoint >= 1, n >= 1).
// threads > 1 splits the points over a thread team with one barrier per selected point; scratch
// holds fps_scratch_floats(n, t) floats for some t >= threads.
void furthest_point_sample(const float* xyz, int stride, int n, int npoint, int32_t* out,
                           float* scratch, int threads);

// Single-threaded, publishing progress for a consumer running concurrently: after out[j] is
// written, progress->store(j + 1, release) every `every` points and at the end.
void furthest_point_sample_publish(const float* xyz, int stride, int n, int npoint, int32_t* out,
                                   float* scratch, std::atomic<int>* progress, int every);

// Plain scalar version of the same semantics: the test oracle.
void furthest_point_sample_naive(const float* xyz, int stride, int n, int npoint, int32_t* out);

}  // namespace mmism
