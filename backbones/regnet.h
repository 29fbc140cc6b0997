// RGB backbone (docs/model.md §1): torchvision 0.14 regnet_x_400mf() without avgpool / fc,
// state_dict names unchanged under a prefix ("backbone_rgb."). Outputs C1 (stem) .. C5 (block4).
//
// Block = ResBottleneckBlock: f.a 1x1+BN+ReLU, f.b 3x3 grouped (group width 16, stride in the
// first block of a stage)+BN+ReLU, f.c 1x1+BN, residual (proj 1x1 stride s + BN when the shape
// changes), add, ReLU. With a projection, f.c and proj are one 1x1 conv over the stacked input
// [f.b output ‖ strided block input] (weights [Wc | Wp], bias bc + bp, ReLU fused), so the add
// costs nothing; identity blocks add the residual and the ReLU in f.c's epilogue
// (Conv2d::run_residual), in registers. On the large maps (stages 1-2) a block runs by bands
// of rows instead, layer after layer per band while the band is in cache, and on the small maps
// (stages 3-4) split over f.b's groups, one team and one barrier per block
// (src/kernels/bottleneck.h).
#pragma once
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/runtime/stage_timer.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class RegNetX400MF {
 public:
  static constexpr int kLevels = 5;  // C1..C5

  // Per-run intermediates (planned once by plan(), reused by every run()).
  struct Work {
    Tensor a;        // f.a output
    Tensor stacked;  // [f.b output ‖ strided input]
    Tensor ping;     // block output ping-pong partner of the stage output
  };

  RegNetX400MF() = default;
  // `prefix` ends with a dot ("backbone_rgb."); input size in_h x in_w (multiples of 32).
  // Throws WeightsError naming the missing or mis-shaped tensor.
  RegNetX400MF(const WeightsFile& w, const std::string& prefix, int in_h, int in_w);

  // level 1..5 (C1..C5)
  int channels(int level) const { return level_c_.at(level - 1); }
  int height(int level) const { return level_h_.at(level - 1); }
  int width(int level) const { return level_w_.at(level - 1); }

  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // rgb: 3 x in_h x in_w. out[k] = C(k+1) with channels(k+1) x height(k+1) x width(k+1); the views
  // may live inside larger buffers (the depth decoder's concat buffers) but must not overlap.
  // stage_times, when given, receives "stem", "stage1" .. "stage4" (for the benchmarks).
  void run(ConstCHW rgb, const std::array<CHW, kLevels>& out, Work& work, float* scratch,
           int threads, std::vector<StageTime>* stage_times = nullptr) const;

 private:
  struct Block {
    int c_in = 0, c_out = 0, w_b = 0, stride = 1;
    int in_h = 0, in_w = 0, out_h = 0, out_w = 0;
    bool proj = false;
    bool one_kernel = false;  // computed by one of src/kernels/bottleneck.h's kernels:
    bool by_rows = false;     // bottleneck_rows() (large maps), else bottleneck_groups()
    Conv2d a, b, c;  // c = f.c, or [f.c | proj] on the stacked input when proj
  };
  void run_block(const Block& blk, ConstCHW x, CHW out, Work& work, float* scratch,
                 int threads) const;
  // Where block i of stage s writes: the stage output or the stage's part of `ping`,
  // alternating so that the last block lands in the stage output and no block writes over its
  // own input.
  CHW block_out(int s, int i, const std::array<CHW, kLevels>& out, Work& work, int threads) const;

  int in_h_ = 0, in_w_ = 0;
  Conv2d stem_;
  std::vector<std::vector<Block>> stages_;
  std::array<bool, 4> chained_{};  // every block of the stage by groups: one team for the stage
  std::array<int, kLevels> level_c_{}, level_h_{}, level_w_{};
  std::array<double, kLevels> level_flops_{};  // stem, stage1 .. stage4
  size_t scratch_ = 0, a_floats_ = 0, stacked_floats_ = 0, ping_floats_ = 0;
  // Scratch regions (floats from the start, see the constructor): the band buffers of
  // kBandThreads threads from band_off_, band_stride() apart, and the group buffers.
  size_t band_off_ = 0, band_slot_ = 0, groups_off_ = 0, groups_floats_ = 0;
  size_t band_stride() const { return 2 * band_slot_; }  // a buffer and an unused slot
  // Where a run on `threads` puts the band and the group buffers: apart with a team, both at
  // the start for one thread.
  size_t bands_at(int threads) const { return threads > 1 ? band_off_ : 0; }
  size_t groups_at(int threads) const { return threads > 1 ? groups_off_ : 0; }
  size_t ping_off_ = 0;  // where the stages by groups' part of ping starts (with a team)
  double flops_ = 0;
};

}  // namespace mmism
