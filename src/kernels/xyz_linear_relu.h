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

// Layer 1's weights for grouped_layer1: W (3 x n) and b as above; with kf > 0, Wf (kf x n,
// row k the weights of raw feature k) for the feature part computed on the fly.
struct Layer1Weights {
  const float* w = nullptr;
  const float* b = nullptr;
  const float* wf = nullptr;
  int kf = 0;
  int n = 0;  // a multiple of 16
};

// Where a grouped row's point comes from: coordinates xyz + p*xs, and its feature part either
// read from a per-point table (pf + p*ldpf) or computed from its raw features (feat + p*ldf,
// Layer1Weights::kf of them); neither for xyz-only layers.
struct GroupSource {
  const float* xyz = nullptr;
  int xs = 3;
  const float* pf = nullptr;
  int64_t ldpf = 0;
  const float* feat = nullptr;
  int64_t ldf = 0;
};

// Rows q < nrows of one centre c: point p = ids[q], g = (xyz[p] - c) / r (a division, as the
// reference's normalize_xyz) and H row q = xyz_linear_relu(g, W, f_p, b). A feature part computed
// on the fly is the multiply-add chain of PointLinear (from 0, k in order, fused where the ISA
// has FMA), so it equals the table PointLinear would have made bit for bit.
void grouped_layer1(const GroupSource& src, const Layer1Weights& w, const float* centre, float r,
                    const int32_t* ids, int nrows, float* H, int64_t ldh);

}  // namespace mmism
