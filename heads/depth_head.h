// Depth-completion head (ARCHITECTURE.md §4), Monodepth2 DepthDecoder layout, scale 0 only.
// ConvBlock = reflection-padded 3x3 conv + bias + ELU; per level i = 4..0:
//   x = upconv{i}_0(x); x = nearest_x2(x); if i > 0: x = cat(x, E{i-1}); x = upconv{i}_1(x)
// then disp0 = sigmoid(dispconv0(x)) and depth = 1 / (1/max + (1/min - 1/max) * disp0).
//
// The concat of level i >= 1 costs no copy: the caller owns a buffer of cat_channels(i) channels
// at E{i-1}'s size whose tail (from channel dec_channels(i)) already holds E{i-1} — the backbones
// write their features straight there — and the head writes the upsampled x into its head.
#pragma once
#include <array>
#include <cstddef>
#include <string>

#include "kernels/conv2d.h"
#include "runtime/tensor.h"
#include "weights/weights_file.h"

namespace mmism {

class DepthHead {
 public:
  static constexpr int kLevels = 5;
  struct Work {
    Tensor x0;   // upconv{i}_0 output (before upsampling)
    Tensor x1;   // upconv{i}_1 output
    Tensor up0;  // level 0 upsampled input (no skip at level 0)
  };

  DepthHead() = default;
  // enc_c/h/w: channels and sizes of E0..E4. Loads upconv{0..4}_{0,1} and dispconv0 only.
  DepthHead(const WeightsFile& w, const std::string& prefix, const std::array<int, kLevels>& enc_c,
            const std::array<int, kLevels>& enc_h, const std::array<int, kLevels>& enc_w,
            float min_depth, float max_depth);

  int dec_channels(int i) const { return dec_c_.at(i); }
  // Level i in 1..4: the concat buffer [D[i] upsampled ‖ E{i-1}], enc size of level i-1.
  int cat_channels(int i) const { return dec_c_.at(i) + enc_c_.at(i - 1); }
  int out_height() const { return 2 * enc_h_[0]; }
  int out_width() const { return 2 * enc_w_[0]; }

  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // e4: E4. cat[i-1] for i = 1..4: the concat buffers described above. disp0, depth:
  // 1 x out_height x out_width.
  void run(ConstCHW e4, const std::array<CHW, 4>& cat, Work& work, CHW disp0, CHW depth,
           float* scratch, int threads) const;

 private:
  std::array<int, kLevels> enc_c_{}, enc_h_{}, enc_w_{}, dec_c_{};
  std::array<Conv2d, kLevels> up0_, up1_;  // upconv{i}_0, upconv{i}_1
  Conv2d disp_;
  float min_disp_ = 0, disp_range_ = 0;
  size_t scratch_ = 0, x0_floats_ = 0, x1_floats_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
