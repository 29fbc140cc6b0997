// Human-pose head (docs/model.md §7): six CenterNet heads on P2' (64ch, 48x64), each
// Conv3x3(64,64)+bias, ReLU, Conv1x1(64,out)+bias. The six first convs read the same input, so
// they run as one Conv2d of 6 x 64 output channels (one GEMM), and each head's 1x1 conv reads
// its 64-channel slice of every pixel tile while the tile is in L1
// (Conv2d::run_pointwise_tails): the 6 x 64 hidden map is never stored.
#pragma once
#include <array>
#include <cstddef>
#include <string>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class PoseHead {
 public:
  static constexpr int kHeads = 6;
  // In the reference's order (tools/mmism_ref/head_pose.py POSE_HEADS).
  enum Head { HM = 0, WH, REG, HPS, HM_HP, HP_OFFSET };
  static const char* head_name(int h);

  struct Work {};  // nothing per run: the hidden slices live in the conv's tiles

  PoseHead() = default;
  PoseHead(const WeightsFile& weights, const std::string& prefix, int num_joints, int h, int w);

  int out_channels(int head) const { return out_c_.at(head); }
  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // p2: 64 x h x w. out[head]: out_channels(head) x h x w, raw (pre-sigmoid).
  void run(ConstCHW p2, const std::array<CHW, kHeads>& out, Work& work, float* scratch,
           int threads) const;

 private:
  int h_ = 0, w_ = 0;
  Conv2d first_;
  std::array<Conv2d, kHeads> second_;
  std::array<int, kHeads> out_c_{};
  size_t scratch_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
