// Depth-completion head (docs/model.md §4), Monodepth2 DepthDecoder layout, scale 0 only.
// ConvBlock = reflection-padded 3x3 conv + bias + ELU; per level i = 4..0:
//   x = upconv{i}_0(x); x = nearest_x2(x); if i > 0: x = cat(x, E{i-1}); x = upconv{i}_1(x)
// then disp0 = sigmoid(dispconv0(x)) and depth = 1 / (1/max + (1/min - 1/max) * disp0).
//
// upconv{i}_1 is computed without the upsample or the concat. Its weights split into the part
// reading the upsampled x and the part reading E{i-1}. On a nearest-x2 upsample U of x, a
// reflection-padded 3x3 conv sees only 2x2 distinct source pixels per output pixel, and U's
// reflected border row is x's edge row: so the output at (2y+a, 2x+b) is a 2x2 conv of x padded by
// edge replication, with weights summed per phase (a, b) — the four phases run as one conv of
// 4x the output channels on the padded x (4/9 of the FLOPs). The E part is an ordinary
// reflection-padded 3x3 conv at full size; the phases are interleaved onto it, then ELU. The
// last level (no E part) writes its output rows straight from the phase weights
// (src/kernels/phase_conv.h).
#pragma once
#include <array>
#include <cstddef>
#include <string>

#include "src/kernels/conv2d.h"
#include "src/kernels/phase_conv.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class DepthHead {
 public:
  static constexpr int kLevels = 5;
  struct Work {
    Tensor x0;   // upconv{i}_0 output (low resolution)
    Tensor pad;  // x0 with a 1-pixel edge-replicated border (or its four phase windows)
    Tensor q;    // the four phase outputs, 4*D x (h+1) x (w+1) (or 4 x D x h x w; none at level 0)
    Tensor x1;   // upconv{i}_1 output (full resolution)
  };

  DepthHead() = default;
  // enc_c/h/w: channels and sizes of E0..E4. Loads upconv{0..4}_{0,1} and dispconv0 only
  // (dispconv1..3, training-only outputs, are skipped).
  DepthHead(const WeightsFile& w, const std::string& prefix, const std::array<int, kLevels>& enc_c,
            const std::array<int, kLevels>& enc_h, const std::array<int, kLevels>& enc_w,
            float min_depth, float max_depth);

  int dec_channels(int i) const { return dec_c_.at(i); }
  int out_height() const { return 2 * enc_h_[0]; }
  int out_width() const { return 2 * enc_w_[0]; }

  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }  // as computed (phase form)

  // e[0..4] = E0..E4; disp0, depth: 1 x out_height x out_width.
  void run(const std::array<ConstCHW, kLevels>& e, Work& work, CHW disp0, CHW depth, float* scratch,
           int threads) const;

 private:
  struct Level {
    int d = 0, skip_c = 0;  // decoder channels, E{i-1} channels (0 at level 0)
    int h = 0, w = 0;       // size of upconv{i}_0's input / output (before the upsample)
    Conv2d up0;             // upconv{i}_0
    Conv2d phase;           // 2x2 conv on the padded x0, 4*d outputs, carries the bias
    // Level 0 (no skip): the same phases written interleaved with the ELU, no q map (it would
    // be 3.2 MB at 192x256). With a skip conv the sum comes first; adding onto the skip output
    // inside the tiles measured slower than the separate interleave pass.
    bool fused = false;
    PhaseUpConv phase_fused;
    // Small levels (split): one 2x2 conv of d outputs per phase (a, b) on the (h+1) x (w+1)
    // window of the padded x0 at offset (a, b), so each phase computes exactly h x w pixels
    // (the joint conv's (h+1) x (w+1) output is ~30% waste at 6x8, and its odd width fills
    // the kernels' 8-wide pixel tiles badly).
    bool split = false;
    std::array<Conv2d, 4> phase_ab;
    Conv2d skip;            // 3x3 reflection-padded conv on E{i-1}, no bias (i > 0)
  };
  std::array<int, kLevels> enc_c_{}, enc_h_{}, enc_w_{}, dec_c_{};
  std::array<Level, kLevels> lv_;
  Conv2d disp_;
  float min_disp_ = 0, disp_range_ = 0;
  size_t scratch_ = 0, x0_floats_ = 0, pad_floats_ = 0, q_floats_ = 0, x1_floats_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
