// One shared-MLP layer of the point branch (a 1x1 Conv1d/Conv2d, BN folded, ReLU fused) on
// point-major activations: Y[rows x out] = act(X[rows x in] W^T + b). Point-major rows make
// the PointNet++ grouping a row gather and the max-pool over nsample a max over consecutive
// rows, which run_maxpool() fuses into the GEMM epilogue so the last SA layer is never stored.
// Weights are packed at construction into 32-column strips; run() allocates nothing.
#pragma once
#include <cstdint>
#include <vector>

#include "src/runtime/tensor.h"

namespace mmism {

class PointLinear {
 public:
  static constexpr int kStrip = 32;  // output columns per packed strip (and padding unit)
  static constexpr int kRows = 8;    // rows per micro-tile

  PointLinear() = default;
  // weight: out x in row-major (BN already folded); bias: out values or empty (zeros).
  PointLinear(int in, int out, const std::vector<float>& weight, const std::vector<float>& bias,
              bool relu);

  int in() const { return in_; }
  int out() const { return out_; }
  int out_padded() const { return out_pad_; }  // multiple of kStrip; Y must have this many columns
  bool relu() const { return relu_; }
  // Skip, per 8-row tile, the input columns that are zero in all 8 rows (in run, run_concat
  // and run_maxpool_tiles; not on the rows after the last whole tile). Each FMA skipped would
  // add a +-0 product to an accumulator, which leaves it as it was, so the results are the same
  // bits (except the sign of a sum that is exactly zero; and a non-finite weight times a skipped
  // zero gives no NaN). Pays for inputs after a ReLU whose tiles often share zero columns (the
  // set abstractions' layers 2-3: ~30 % of them); elsewhere it costs 0-4 %. Set once, before
  // the layer is shared between threads.
  void set_skip_zero_columns(bool on);
  bool skips_zero_columns() const { return skip_zero_columns_; }
  const float* bias() const { return bias_.data(); }
  double flops(int64_t rows) const { return 2.0 * double(rows) * in_ * out_; }

  // Y (rows x out_padded, row stride ldy) = act(X W^T + b); padding columns come out 0.
  void run(const float* X, int64_t ldx, int rows, float* Y, int64_t ldy) const;
  // The same on rows given in two parts: columns [0, k1) of each row from X1 (stride ld1), the
  // other in - k1 from X2 (stride ld2), as if concatenated. The FMAs and their order are those
  // of run() on the concatenated rows (the bits are the same), without building them: for a
  // layer over [features || other features] (FP, the semantic fusion) that saves the copy.
  void run_concat(const float* X1, int64_t ld1, int k1, const float* X2, int64_t ld2, int rows, float* Y,
                  int64_t ldy) const;
  // Rows split over a thread team.
  void run_parallel(const float* X, int64_t ldx, int rows, float* Y, int64_t ldy, int threads) const;
  // pooled[g] = max over rows [g*group, (g+1)*group) of relu(X W^T + b). ReLU layers only;
  // group % kRows == 0 and rows % group == 0. pooled: rows/group x out_padded, stride ldp.
  void run_maxpool(const float* X, int64_t ldx, int rows, int group, float* pooled, int64_t ldp) const;
  // Variable groups: tile t (rows [8t, 8t+8)) is max-pooled into pooled + owner[t] * ldp.
  // The caller zeroes the pooled rows first.
  void run_maxpool_tiles(const float* X, int64_t ldx, int tiles, const int32_t* owner, float* pooled,
                         int64_t ldp) const;

 private:
  // W (in x out_pad floats) fits in L1 next to the row tiles: loop tiles outer.
  bool small_weights() const { return int64_t(in_) * out_pad_ * 4 <= 32 * 1024; }
  // run() and run_concat(): the row's k < k1 from X1, the rest from X2 (k1 == in: X1 only).
  void run_parts(const float* X1, int64_t ld1, int k1, const float* X2, int64_t ld2, int rows, float* Y,
                 int64_t ldy) const;
  int in_ = 0, out_ = 0, out_pad_ = 0;
  bool relu_ = false;
  bool skip_zero_columns_ = false;
  Tensor packed_;            // [out_pad/32][in][32]
  std::vector<float> bias_;  // out_pad
};

}  // namespace mmism
