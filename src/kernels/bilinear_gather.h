// Bilinear gather of class planes at per-point taps (the semantic sampler of docs/model.md
// §8.6): out[i*ldo + c] = float(w2*(w0*P00 + w1*P01) + w3*(w0*P10 + w1*P11)) in float64, the
// products and sums as separate operations in that order (det3d.py sample_semantics).
#pragma once
#include <cstdint>

#include "src/runtime/tensor.h"

namespace mmism {

// One point's taps on a plane: offsets of (y0,x0), (y0,x1), (y1,x0), (y1,x1) and the weights
// 1-ax, ax, 1-ay, ay.
struct BilinearTap {
  int32_t off[4];
  double w[4];
};

// n points (taps[0..n)) over the planes' C channels, point-major into out (row stride ldo).
void bilinear_gather(ConstCHW planes, const BilinearTap* taps, int n, float* out, int64_t ldo);
// The same with point b's values in row rows[b] of out: a caller that orders its points by
// image row (so consecutive points read the same lines of every plane) keeps each point's row.
void bilinear_gather_rows(ConstCHW planes, const BilinearTap* taps, const int32_t* rows, int n, float* out,
                          int64_t ldo);
// The oracle: one point and one channel at a time.
void bilinear_gather_naive(ConstCHW planes, const BilinearTap* taps, int n, float* out, int64_t ldo);

}  // namespace mmism
