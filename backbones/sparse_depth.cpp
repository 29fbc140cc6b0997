#include "backbones/sparse_depth.h"

#include <algorithm>
#include <stdexcept>

#include "src/layers/load_layers.h"
#include "src/runtime/check_chw.h"

namespace mmism {
namespace {

constexpr int kWidths[4] = {16, 32, 64, 128};


}  // namespace

SparseDepthBackbone::SparseDepthBackbone(const WeightsFile& w, const std::string& prefix, int in_h,
                                         int in_w)
    : in_h_(in_h), in_w_(in_w) {
  int c = 2, h = in_h, wd = in_w;
  for (int s = 0; s < kLevels; ++s) {
    const std::string p = prefix + "stage" + std::to_string(s + 1) + ".";
    const int stride = s == 0 ? 1 : 2;
    Conv2d& c0 = convs_[2 * s];
    Conv2d& c1 = convs_[2 * s + 1];
    c0 = load_conv(w, p + "0.0", Bias::No, p + "0.1", conv_spec(c, kWidths[s], 3, Act::ReLU, stride));
    scratch_ = std::max(scratch_, c0.scratch_floats(h, wd));
    flops_ += c0.flops(h, wd);
    h = c0.out_h(h);
    wd = c0.out_w(wd);
    mid_floats_ = std::max(mid_floats_, size_t(kWidths[s]) * h * wd);
    c1 = load_conv(w, p + "1.0", Bias::No, p + "1.1", conv_spec(kWidths[s], kWidths[s], 3, Act::ReLU));
    scratch_ = std::max(scratch_, c1.scratch_floats(h, wd));
    flops_ += c1.flops(h, wd);
    c = kWidths[s];
    level_c_[s] = c;
    level_h_[s] = h;
    level_w_[s] = wd;
  }
}

void SparseDepthBackbone::run(ConstCHW sparse, const std::array<CHW, kLevels>& out, Work& work,
                              float* scratch, int threads) const {
  check_chw(sparse, 2, in_h_, in_w_, "SparseDepthBackbone", "input");
  for (int l = 0; l < kLevels; ++l)
    check_chw(out[l], level_c_[l], level_h_[l], level_w_[l], "SparseDepthBackbone", "output");
  if (work.mid.numel() < int64_t(mid_floats_)) throw std::logic_error("SparseDepthBackbone: work not planned");
  ConstCHW x = sparse;
  for (int s = 0; s < kLevels; ++s) {
    CHW mid{work.mid.data(), level_c_[s], level_h_[s], level_w_[s]};
    convs_[2 * s].run(x, mid, scratch, threads);
    convs_[2 * s + 1].run(mid, out[s], scratch, threads);
    x = out[s];
  }
}

}  // namespace mmism
