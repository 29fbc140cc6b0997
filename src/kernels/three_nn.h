// Three nearest neighbours and VoteNet's inverse-distance interpolation (docs/model.md §8.5,
// point_ops.py): the three smallest d2 = ((dx*dx + dy*dy) + dz*dz) in float32 scanning the
// known points in index order with strict '<' (earlier index wins ties); fewer than three known
// points leave index 0 and d2 = inf. dist = sqrt(d2); r = 1/(dist + 1e-8f);
// w = r / ((r0 + r1) + r2); out = (f[i0]*w0 + f[i1]*w1) + f[i2]*w2, all float32.
#pragma once
#include <cstddef>
#include <cstdint>

namespace mmism {

size_t three_nn_scratch_floats(int m);

// unknown: n points (stride us), known: m points (stride ks). idx, dist: n x 3.
void three_nn(const float* unknown, int us, int n, const float* known, int ks, int m, int32_t* idx,
              float* dist, float* scratch, int threads);
// The same in two steps, for row-split callers: the known points to SoA in scratch once, then
// any range [j0, j1) of unknown points.
void three_nn_prepare(const float* known, int ks, int m, float* scratch);
void three_nn_rows(const float* unknown, int us, int j0, int j1, int m, const float* scratch,
                   int32_t* idx, float* dist);
void three_nn_naive(const float* unknown, int us, int n, const float* known, int ks, int m,
                    int32_t* idx, float* dist);

// weights (n x 3) from dist (n x 3).
void interpolation_weights(const float* dist, int n, float* weight);

// out[i][0..C) = weighted sum of the rows idx[i][k] of feat (point-major, stride ldf);
// out row stride ldo.
void three_interpolate(const float* feat, int64_t ldf, int C, const int32_t* idx,
                       const float* weight, int n, float* out, int64_t ldo, int threads);

}  // namespace mmism
