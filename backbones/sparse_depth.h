// Sparse-depth backbone (docs/model.md §2): four stages of two ConvBNReLU(3x3) on the
// 2 x 48 x 64 sparse grid (depth, validity); the first conv of stages 2-4 has stride 2.
// Outputs S2 (16ch, 48x64), S3 (32, 24x32), S4 (64, 12x16), S5 (128, 6x8).
#pragma once
#include <array>
#include <cstddef>
#include <string>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class SparseDepthBackbone {
 public:
  static constexpr int kLevels = 4;  // S2..S5
  struct Work {
    Tensor mid;  // output of the first conv of a stage
  };

  SparseDepthBackbone() = default;
  // `prefix` ends with a dot ("backbone_spd."); in_h x in_w = sparse grid size.
  SparseDepthBackbone(const WeightsFile& w, const std::string& prefix, int in_h, int in_w);

  // level 2..5 (S2..S5)
  int channels(int level) const { return level_c_.at(level - 2); }
  int height(int level) const { return level_h_.at(level - 2); }
  int width(int level) const { return level_w_.at(level - 2); }

  void plan(Work& work) const {
    work.mid.resize({int64_t(mid_floats_)});
    work.mid.fill(0.f);  // first touch at plan time, not in the first run
  }
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // sparse: 2 x in_h x in_w; out[k] = S(k+2) (views, may live inside larger buffers).
  void run(ConstCHW sparse, const std::array<CHW, kLevels>& out, Work& work, float* scratch,
           int threads) const;

 private:
  int in_h_ = 0, in_w_ = 0;
  std::array<Conv2d, 2 * kLevels> convs_;
  std::array<int, kLevels> level_c_{}, level_h_{}, level_w_{};
  size_t scratch_ = 0, mid_floats_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
