// Conv2d: construction (validation, BN folding) and dispatch to the kernels in conv2d_impl.
#include "src/kernels/conv2d.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "src/kernels/conv2d_impl.h"

namespace mmism {

namespace {
std::string spec_str(const Conv2d::Spec& s) {
  return "Conv2d(" + std::to_string(s.in_c) + "->" + std::to_string(s.out_c) + ", k" +
         std::to_string(s.kh) + "x" + std::to_string(s.kw) + ", s" + std::to_string(s.stride) +
         ", p" + std::to_string(s.pad) + ", d" + std::to_string(s.dilation) + ", g" +
         std::to_string(s.groups) + ")";
}
}  // namespace

void fold_batchnorm(const BatchNormParams& bn, std::vector<float>& weight, std::vector<float>& bias,
                    int out_c) {
  if (out_c <= 0 || weight.size() % size_t(out_c) != 0)
    throw std::invalid_argument("fold_batchnorm: weight size " + std::to_string(weight.size()) +
                                " is not a multiple of out_c " + std::to_string(out_c));
  const size_t n = size_t(out_c);
  if (bn.gamma.size() != n || bn.beta.size() != n || bn.mean.size() != n || bn.var.size() != n)
    throw std::invalid_argument("fold_batchnorm: BatchNorm parameters must have " +
                                std::to_string(out_c) + " channels");
  if (!bias.empty() && bias.size() != n)
    throw std::invalid_argument("fold_batchnorm: bias has " + std::to_string(bias.size()) +
                                " values, expected " + std::to_string(out_c));
  if (bias.empty()) bias.assign(n, 0.f);
  const size_t per = weight.size() / n;
  for (size_t o = 0; o < n; ++o) {
    // Computed in double so the folded conv stays within float rounding of conv -> bn.
    const double scale = double(bn.gamma[o]) / std::sqrt(double(bn.var[o]) + double(bn.eps));
    for (size_t i = 0; i < per; ++i) weight[o * per + i] = float(weight[o * per + i] * scale);
    bias[o] = float((double(bias[o]) - bn.mean[o]) * scale + bn.beta[o]);
  }
}

Conv2d::Spec conv_spec(int in_c, int out_c, int k, Act act, int stride, int groups) {
  Conv2d::Spec s;
  s.in_c = in_c;
  s.out_c = out_c;
  s.kh = s.kw = k;
  s.stride = stride;
  s.pad = k / 2;
  s.groups = groups;
  s.act = act;
  return s;
}

Conv2d::Conv2d(const Spec& spec, const std::vector<float>& weight, const std::vector<float>& bias,
               const BatchNormParams* bn)
    : spec_(spec) {
  const Spec& s = spec;
  if (s.in_c <= 0 || s.out_c <= 0 || s.kh <= 0 || s.kw <= 0 || s.stride <= 0 || s.pad < 0 ||
      s.dilation <= 0 || s.groups <= 0)
    throw std::invalid_argument(spec_str(s) + ": non-positive size in spec");
  if (s.in_c % s.groups != 0 || s.out_c % s.groups != 0)
    throw std::invalid_argument(spec_str(s) + ": channels not divisible by groups");
  const size_t expect = size_t(s.out_c) * (s.in_c / s.groups) * s.kh * s.kw;
  if (weight.size() != expect)
    throw std::invalid_argument(spec_str(s) + ": weight has " + std::to_string(weight.size()) +
                                " values, expected " + std::to_string(expect));
  if (!bias.empty() && bias.size() != size_t(s.out_c))
    throw std::invalid_argument(spec_str(s) + ": bias has " + std::to_string(bias.size()) +
                                " values, expected " + std::to_string(s.out_c));
  weight_ = weight;
  bias_ = bias.empty() ? std::vector<float>(size_t(s.out_c), 0.f) : bias;
  if (bn) fold_batchnorm(*bn, weight_, bias_, s.out_c);
  weight_ = conv_impl::pack_weight(s, weight_);
}

int Conv2d::out_h(int in_h) const {
  return (in_h + 2 * spec_.pad - spec_.dilation * (spec_.kh - 1) - 1) / spec_.stride + 1;
}
int Conv2d::out_w(int in_w) const {
  return (in_w + 2 * spec_.pad - spec_.dilation * (spec_.kw - 1) - 1) / spec_.stride + 1;
}

size_t Conv2d::scratch_floats(int in_h, int in_w) const {
  return conv_impl::scratch_floats(spec_, in_h, in_w, out_h(in_h), out_w(in_w));
}

double Conv2d::flops(int in_h, int in_w) const {
  return 2.0 * spec_.out_c * (spec_.in_c / spec_.groups) * spec_.kh * spec_.kw *
         double(out_h(in_h)) * out_w(in_w);
}

void Conv2d::check_run(ConstCHW in, CHW out, float* scratch) const {
  const Spec& s = spec_;
  if (in.c != s.in_c)
    throw std::invalid_argument(spec_str(s) + ": input has " + std::to_string(in.c) + " channels");
  const int oh = out_h(in.h), ow = out_w(in.w);
  if (in.h <= 0 || in.w <= 0 || oh <= 0 || ow <= 0)
    throw std::invalid_argument(spec_str(s) + ": input " + std::to_string(in.h) + "x" +
                                std::to_string(in.w) + " too small");
  if (s.pad_mode == PadMode::Reflect && (s.pad >= in.h || s.pad >= in.w))
    throw std::invalid_argument(spec_str(s) + ": reflection padding must be smaller than the input");
  if (out.c != s.out_c || out.h != oh || out.w != ow)
    throw std::invalid_argument(spec_str(s) + ": output view is " + std::to_string(out.c) + "x" +
                                std::to_string(out.h) + "x" + std::to_string(out.w) + ", expected " +
                                std::to_string(s.out_c) + "x" + std::to_string(oh) + "x" +
                                std::to_string(ow));
  if (!in.data || !out.data) throw std::invalid_argument(spec_str(s) + ": null tensor view");
  if (scratch_floats(in.h, in.w) > 0 && !scratch)
    throw std::invalid_argument(spec_str(s) + ": scratch required");
}

void Conv2d::run(ConstCHW in, CHW out, float* scratch, int threads) const {
  check_run(in, out, scratch);
  conv_impl::run(spec_, weight_.data(), bias_.data(), in, out, scratch, threads < 1 ? 1 : threads);
}

void Conv2d::run_residual(ConstCHW in, ConstCHW residual, CHW out, int threads) const {
  const Spec& s = spec_;
  if (conv_impl::choose_path(s) != conv_impl::Path::Pointwise)
    throw std::invalid_argument(spec_str(s) + ": a fused residual needs a 1x1 stride-1 conv");
  check_run(in, out, nullptr);
  if (residual.c != out.c || residual.h != out.h || residual.w != out.w || !residual.data)
    throw std::invalid_argument(spec_str(s) + ": residual view is " + std::to_string(residual.c) + "x" +
                                std::to_string(residual.h) + "x" + std::to_string(residual.w) +
                                ", expected the output's shape");
  conv_impl::run_pointwise(s, weight_.data(), bias_.data(), in, out, threads < 1 ? 1 : threads,
                           residual.data);
}

void Conv2d::run_pointwise_tails(ConstCHW in, int slice, const Conv2d* tails, const CHW* outs, float* scratch,
                                 int threads) const {
  const Spec& s = spec_;
  if (conv_impl::choose_path(s) != conv_impl::Path::Blocked || s.groups != 1 || slice <= 0 ||
      slice % 8 != 0 || slice > conv_impl::kMaxTailSlice || s.out_c % slice != 0)
    throw std::invalid_argument(spec_str(s) + ": 1x1 tails need a dense blocked conv and slices of 8..64 channels");
  const int oh = out_h(in.h), ow = out_w(in.w), n = s.out_c / slice;
  // Below one packet of pixels (16 floats at most) the pointwise kernel sums in scalar code:
  // tails on such maps would not round as the 1x1 convs do.
  if (int64_t(oh) * ow < 16)
    throw std::invalid_argument(spec_str(s) + ": 1x1 tails need a map of 16 pixels at least");
  // Checks `in` and scratch (the output view is only the shape here: never written).
  check_run(in, CHW{outs[0].data, s.out_c, oh, ow}, scratch);
  std::array<conv_impl::PointwiseTail, conv_impl::kMaxTails> ts;  // no allocation per run
  if (n > conv_impl::kMaxTails)
    throw std::invalid_argument(spec_str(s) + ": more than " + std::to_string(conv_impl::kMaxTails) + " 1x1 tails");
  for (int i = 0; i < n; ++i) {
    const Spec& t = tails[i].spec_;
    if (conv_impl::choose_path(t) != conv_impl::Path::Pointwise || t.groups != 1 || t.in_c != slice)
      throw std::invalid_argument(spec_str(t) + ": a 1x1 tail must be a 1x1 stride-1 conv of the slice");
    tails[i].check_run(ConstCHW(in.data, slice, oh, ow), outs[i], nullptr);
    ts[size_t(i)] = {tails[i].weight_.data(), tails[i].bias_.data(), t.out_c, t.act, outs[i]};
  }
  conv_impl::pixel_tile_conv_tails(s, weight_.data(), bias_.data(), in, slice, ts.data(), scratch,
                                   threads < 1 ? 1 : threads);
}

}  // namespace mmism
