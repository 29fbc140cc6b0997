#include "weights/load_layers.h"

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

Conv2d load_conv(const WeightsFile& w, const std::string& conv, const std::string& bn_prefix,
                 const Conv2d::Spec& spec, float bn_eps) {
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
  if (w.has(conv + ".bias")) bias = w.floats(conv + ".bias", {spec.out_c});
  if (bn_prefix.empty()) return Conv2d(spec, weight, bias, nullptr);
  BatchNormParams bn = load_batchnorm(w, bn_prefix, spec.out_c, bn_eps);
  return Conv2d(spec, weight, bias, &bn);
}

}  // namespace mmism
