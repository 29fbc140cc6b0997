// Builds kernel layers from weights-file tensors by their state_dict names, checking shapes.
#pragma once
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/kernels/point_linear.h"
#include "src/weights/weights_file.h"

namespace mmism {

// Whether a conv has its own bias (PyTorch bias=True). Bias::Yes requires `<conv_prefix>.bias`;
// with Bias::No a stored bias is left unread, so the file fails WeightsFile::check_all_used().
enum class Bias { No, Yes };

// Conv2d (weight [out, in/groups, kh, kw]) or Conv1d (weight [out, in, 1], treated as 1x1) at
// `conv_prefix` (".weight", ".bias" when `bias` is Bias::Yes), optionally followed by the BatchNorm at
// `bn_prefix` (".weight", ".bias", ".running_mean", ".running_var"; "" = no BN), folded in.
// spec.in_c / out_c / kh / kw must agree with the stored shape; throws WeightsError otherwise.
Conv2d load_conv(const WeightsFile& w, const std::string& conv_prefix, Bias bias,
                 const std::string& bn_prefix, const Conv2d::Spec& spec, float bn_eps = 1e-5f);

// A BatchNorm's parameters at `prefix` (num_features channels).
BatchNormParams load_batchnorm(const WeightsFile& w, const std::string& prefix, int num_features,
                               float eps);

// Folded 1x1 conv weights (out x in) and bias from `conv_prefix`.weight ([out, in], [out, in, 1]
// or [out, in, 1, 1]) and `.bias` when `bias` is Bias::Yes, with the BatchNorm at `bn_prefix` ("" = none,
// eps 1e-5) folded in. Throws WeightsError naming the tensor on a shape mismatch.
void load_folded_conv1x1(const WeightsFile& w, const std::string& conv_prefix, Bias bias,
                         const std::string& bn_prefix, int in, int out, std::vector<float>& weight,
                         std::vector<float>& folded_bias);
PointLinear load_point_linear(const WeightsFile& w, const std::string& conv_prefix, Bias bias,
                              const std::string& bn_prefix, int in, int out, bool relu);

}  // namespace mmism
