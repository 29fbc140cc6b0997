#include "heads/depth_head.h"

#include <algorithm>
#include <stdexcept>

#include "kernels/resize.h"
#include "weights/load_layers.h"

namespace mmism {
namespace {

constexpr int kDec[5] = {16, 32, 64, 128, 256};

Conv2d::Spec reflect3x3(int in_c, int out_c, Act act) {
  Conv2d::Spec s;
  s.in_c = in_c;
  s.out_c = out_c;
  s.kh = s.kw = 3;
  s.pad = 1;
  s.pad_mode = PadMode::Reflect;
  s.act = act;
  return s;
}

}  // namespace

DepthHead::DepthHead(const WeightsFile& w, const std::string& prefix,
                     const std::array<int, kLevels>& enc_c, const std::array<int, kLevels>& enc_h,
                     const std::array<int, kLevels>& enc_w, float min_depth, float max_depth)
    : enc_c_(enc_c), enc_h_(enc_h), enc_w_(enc_w) {
  for (int i = 0; i < kLevels; ++i) dec_c_[i] = kDec[i];
  for (int i = 1; i < kLevels; ++i)
    if (enc_h[i - 1] != 2 * enc_h[i] || enc_w[i - 1] != 2 * enc_w[i])
      throw std::invalid_argument("DepthHead: each encoder level must halve the previous one");
  if (!(min_depth > 0.f) || !(max_depth > min_depth))
    throw std::invalid_argument("DepthHead: need 0 < min_depth < max_depth");
  // Monodepth2 disp_to_depth in float: min_disp + (max_disp - min_disp) * disp.
  min_disp_ = float(1.0 / double(max_depth));
  disp_range_ = float(1.0 / double(min_depth) - 1.0 / double(max_depth));
  for (int i = kLevels - 1; i >= 0; --i) {
    const std::string p = prefix + "upconv" + std::to_string(i);
    const int cin0 = i == 4 ? enc_c[4] : dec_c_[i + 1];
    // upconv{i}_0 runs at the size of its input: E4 for i = 4, else level i+1's output size.
    const int h_in = i == 4 ? enc_h[4] : enc_h[i];
    const int w_in = i == 4 ? enc_w[4] : enc_w[i];
    up0_[i] = load_conv(w, p + "_0.conv", "", reflect3x3(cin0, dec_c_[i], Act::ELU));
    const int cin1 = dec_c_[i] + (i > 0 ? enc_c[i - 1] : 0);
    up1_[i] = load_conv(w, p + "_1.conv", "", reflect3x3(cin1, dec_c_[i], Act::ELU));
    const int h_out = 2 * h_in, w_out = 2 * w_in;
    flops_ += up0_[i].flops(h_in, w_in) + up1_[i].flops(h_out, w_out);
    scratch_ = std::max({scratch_, up0_[i].scratch_floats(h_in, w_in), up1_[i].scratch_floats(h_out, w_out)});
    x0_floats_ = std::max(x0_floats_, size_t(dec_c_[i]) * h_in * w_in);
    x1_floats_ = std::max(x1_floats_, size_t(dec_c_[i]) * h_out * w_out);
  }
  disp_ = load_conv(w, prefix + "dispconv0.conv", "", reflect3x3(dec_c_[0], 1, Act::Sigmoid));
  flops_ += disp_.flops(out_height(), out_width());
  scratch_ = std::max(scratch_, disp_.scratch_floats(out_height(), out_width()));
}

void DepthHead::plan(Work& work) const {
  work.x0.resize({int64_t(x0_floats_)});
  work.x1.resize({int64_t(x1_floats_)});
  work.up0.resize({1, dec_c_[0], out_height(), out_width()});
  for (Tensor* t : {&work.x0, &work.x1, &work.up0}) t->fill(0.f);
}

void DepthHead::run(ConstCHW e4, const std::array<CHW, 4>& cat, Work& work, CHW disp0, CHW depth,
                    float* scratch, int threads) const {
  if (e4.c != enc_c_[4] || e4.h != enc_h_[4] || e4.w != enc_w_[4])
    throw std::invalid_argument("DepthHead::run: E4 has the wrong size");
  for (int i = 1; i < kLevels; ++i) {
    const CHW& c = cat[i - 1];
    if (c.c != cat_channels(i) || c.h != enc_h_[i - 1] || c.w != enc_w_[i - 1])
      throw std::invalid_argument("DepthHead::run: concat buffer of level " + std::to_string(i) +
                                  " has the wrong size");
  }
  const int oh = out_height(), ow = out_width();
  if (disp0.c != 1 || disp0.h != oh || disp0.w != ow || depth.c != 1 || depth.h != oh || depth.w != ow)
    throw std::invalid_argument("DepthHead::run: disp0 / depth must be 1x" + std::to_string(oh) + "x" +
                                std::to_string(ow));
  if (work.up0.numel() < int64_t(dec_c_[0]) * oh * ow) throw std::logic_error("DepthHead: work not planned");

  ConstCHW x = e4;
  for (int i = kLevels - 1; i >= 0; --i) {
    CHW x0{work.x0.data(), dec_c_[i], x.h, x.w};
    up0_[i].run(x, x0, scratch, threads);
    CHW up = i > 0 ? CHW{cat[i - 1].data, dec_c_[i], 2 * x.h, 2 * x.w}
                   : CHW{work.up0.data(), dec_c_[0], 2 * x.h, 2 * x.w};
    resize_nearest(x0, up, threads);
    ConstCHW in1 = i > 0 ? ConstCHW(cat[i - 1]) : ConstCHW(up);
    CHW x1{work.x1.data(), dec_c_[i], up.h, up.w};
    up1_[i].run(in1, x1, scratch, threads);
    x = x1;
  }
  disp_.run(x, disp0, scratch, threads);
  const int64_t n = disp0.numel();
  const float mn = min_disp_, range = disp_range_;
  for (int64_t i = 0; i < n; ++i) depth.data[i] = 1.f / (mn + range * disp0.data[i]);
}

}  // namespace mmism
