// The first PointNet++ SA layer on grouped rows (docs/model.md §8.5): the relative position
// part of the 1x1 conv plus the point's feature part, then the bias and ReLU:
// h[c] = relu(((gx*W0[c] + gy*W1[c]) + gz*W2[c] [+ f[c]]) + b[c]), as separate multiplies and
// adds in that order on every ISA.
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

// Layer 1's weights for grouped_layer1: W (3 x n) and b as above.
struct Layer1Weights {
  const float* w = nullptr;
  const float* b = nullptr;
  int n = 0;  // a multiple of 16
};

// Where a grouped row's point comes from: coordinates xyz + p*xs, and its feature part (null for
// xyz-only layers) from a table: row p of a per-point table, or with `by_row` row q of a table
// made for these rows.
struct GroupSource {
  const float* xyz = nullptr;
  int xs = 3;
  const float* pf = nullptr;
  int64_t ldpf = 0;
  bool by_row = false;
};

// Rows q < nrows of one centre c: point p = ids[q], g = (xyz[p] - c) / r (a division, as the
// reference's normalize_xyz) and H row q = xyz_linear_relu(g, W, f, b).
void grouped_layer1(const GroupSource& src, const Layer1Weights& w, const float* centre, float r,
                    const int32_t* ids, int nrows, float* H, int64_t ldh);

}  // namespace mmism
