// The first PointNet++ SA layer on one grouped row (docs/model.md §8.5): the relative position
// part of the 1x1 conv plus the per-point feature part computed once per point, then the bias
// and ReLU: h[c] = relu(((gx*W0[c] + gy*W1[c]) + gz*W2[c] [+ f[c]]) + b[c]), as separate
// multiplies and adds in that order on every ISA.
#pragma once
#include <cstdint>

namespace mmism {

// W: 3 rows of n floats (x, y, z weights, ld n apart); f: the point's feature part or null;
// n a multiple of 16 (the point kernels' padding). Writes h[0..n).
void xyz_linear_relu(float gx, float gy, float gz, const float* W, const float* f, const float* b, float* h,
                     int n);
// The oracle: one column at a time.
void xyz_linear_relu_naive(float gx, float gy, float gz, const float* W, const float* f, const float* b,
                           float* h, int n);

}  // namespace mmism
