#include "src/layers/load_layers.h"

#include "src/kernels/conv2d.h"

namespace mmism {

BatchNormParams load_batchnorm(const WeightsFile& w, const std::string& prefix, int n, float eps) {
  BatchNormParams bn;
  bn.gamma = w.floats(prefix + ".weight", {n});
  bn.beta = w.floats(prefix + ".bias", {n});
  bn.mean = w.floats(prefix + ".running_mean", {n});
  bn.var = w.floats(prefix + ".running_var", {n});
  bn.eps = eps;
  return bn;
}

Conv2d load_conv(const WeightsFile& w, const std::string& conv, Bias has_bias,
                 const std::string& bn_prefix, const Conv2d::Spec& spec, float bn_eps) {
  const std::string wname = conv + ".weight";
  const TensorEntry& e = w.entry(wname);
  Shape expect2d{spec.out_c, spec.in_c / spec.groups, spec.kh, spec.kw};
  Shape expect1d{spec.out_c, spec.in_c / spec.groups, spec.kw};
  std::vector<float> weight;
  if (e.shape.size() == 3 && spec.kh == 1)
    weight = w.floats(wname, expect1d);
  else
    weight = w.floats(wname, expect2d);
  std::vector<float> bias;
  if (has_bias == Bias::Yes) bias = w.floats(conv + ".bias", {spec.out_c});
  if (bn_prefix.empty()) return Conv2d(spec, weight, bias, nullptr);
  BatchNormParams bn = load_batchnorm(w, bn_prefix, spec.out_c, bn_eps);
  return Conv2d(spec, weight, bias, &bn);
}

void load_folded_conv1x1(const WeightsFile& w, const std::string& conv_prefix, Bias has_bias,
                         const std::string& bn_prefix, int in, int out, std::vector<float>& weight,
                         std::vector<float>& bias) {
  const std::string wn = conv_prefix + ".weight";
  const TensorEntry& e = w.entry(wn);
  const Shape& s = e.shape;
  bool ok = s.size() >= 2 && s.size() <= 4 && s[0] == out && s[1] == in;
  for (size_t i = 2; ok && i < s.size(); ++i) ok = s[i] == 1;
  if (!ok)
    throw WeightsError(w.source() + ": tensor " + wn + " has shape " + shape_str(s) + ", expected [" +
                       std::to_string(out) + ", " + std::to_string(in) + "(, 1, 1)]");
  weight = w.floats(wn);
  bias.clear();
  if (has_bias == Bias::Yes) bias = w.floats(conv_prefix + ".bias", Shape{int64_t(out)});
  if (!bn_prefix.empty()) {
    const BatchNormParams bn = load_batchnorm(w, bn_prefix, out, 1e-5f);
    fold_batchnorm(bn, weight, bias, out);
  }
}

PointLinear load_point_linear(const WeightsFile& w, const std::string& conv_prefix, Bias bias,
                              const std::string& bn_prefix, int in, int out, bool relu) {
  std::vector<float> wt, b;
  load_folded_conv1x1(w, conv_prefix, bias, bn_prefix, in, out, wt, b);
  return PointLinear(in, out, wt, b, relu);
}

}  // namespace mmism
