#include "heads/pose_head.h"

#include <algorithm>
#include <stdexcept>

#include "src/layers/load_layers.h"

namespace mmism {
namespace {
constexpr int C = 64;        // P2' channels
constexpr int kHidden = 64;  // head_conv
constexpr const char* kNames[PoseHead::kHeads] = {"hm", "wh", "reg", "hps", "hm_hp", "hp_offset"};
}  // namespace

const char* PoseHead::head_name(int h) { return kNames[h]; }

PoseHead::PoseHead(const WeightsFile& w, const std::string& prefix, int num_joints, int h, int wd)
    : h_(h), w_(wd) {
  out_c_ = {1, 2, 2, 2 * num_joints, num_joints, 2};
  std::vector<float> fw, fb;
  fw.reserve(size_t(kHeads) * kHidden * C * 9);
  for (int i = 0; i < kHeads; ++i) {
    const std::string p = prefix + kNames[i];
    const std::vector<float> wi = w.floats(p + ".0.weight", {kHidden, C, 3, 3});
    const std::vector<float> bi = w.floats(p + ".0.bias", {kHidden});
    fw.insert(fw.end(), wi.begin(), wi.end());
    fb.insert(fb.end(), bi.begin(), bi.end());
    second_[i] = load_conv(w, p + ".2", Bias::Yes, "", conv_spec(kHidden, out_c_[i], 1));
    flops_ += second_[i].flops(h, wd);
    scratch_ = std::max(scratch_, second_[i].scratch_floats(h, wd));
  }
  first_ = Conv2d(conv_spec(C, kHeads * kHidden, 3, Act::ReLU), fw, fb);
  flops_ += first_.flops(h, wd);
  scratch_ = std::max(scratch_, first_.scratch_floats(h, wd));
}

void PoseHead::plan(Work&) const {}

void PoseHead::run(ConstCHW p2, const std::array<CHW, kHeads>& out, Work&, float* scratch, int threads) const {
  if (p2.c != C || p2.h != h_ || p2.w != w_) throw std::invalid_argument("PoseHead::run: P2 has the wrong size");
  for (int i = 0; i < kHeads; ++i)
    if (out[i].c != out_c_[i] || out[i].h != h_ || out[i].w != w_)
      throw std::invalid_argument(std::string("PoseHead::run: output ") + kNames[i] + " has the wrong size");
  first_.run_pointwise_tails(p2, kHidden, second_.data(), out.data(), scratch, threads);
}

}  // namespace mmism
