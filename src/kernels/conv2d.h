// 2D convolution layer (groups, stride, dilation, zero or reflection padding, bias, fused
// activation). Weights are taken in PyTorch layout [out_c][in_c/groups][kh][kw] and packed at
// construction; an optional BatchNorm is folded in. run() is const and allocates nothing: the
// caller passes scratch of scratch_floats() floats, planned once.
// A 1x1 conv on a C x 1 x N tensor is the shared MLP / Conv1d of the point branch.
#pragma once
#include <cstddef>
#include <vector>

#include "src/kernels/activation.h"
#include "src/runtime/tensor.h"

namespace mmism {

enum class PadMode { Zero, Reflect };

// Inference BatchNorm: y = (x - mean) / sqrt(var + eps) * gamma + beta.
struct BatchNormParams {
  std::vector<float> gamma, beta, mean, var;
  float eps = 1e-5f;
};

class Conv2d {
 public:
  struct Spec {
    int in_c = 0, out_c = 0;
    int kh = 1, kw = 1;
    int stride = 1, pad = 0, dilation = 1, groups = 1;
    PadMode pad_mode = PadMode::Zero;
    Act act = Act::None;
  };
  Conv2d() = default;
  // weight: out_c*(in_c/groups)*kh*kw floats; bias: out_c floats or empty; bn: optional,
  // folded as conv -> bn -> act. Throws std::invalid_argument on inconsistent sizes.
  Conv2d(const Spec& spec, const std::vector<float>& weight, const std::vector<float>& bias,
         const BatchNormParams* bn = nullptr);

  const Spec& spec() const { return spec_; }
  // The packed weight (conv_impl's layout for this spec) and the folded bias, for kernels that
  // run a layer piece by piece (src/kernels/bottleneck.h).
  const float* packed_weight() const { return weight_.data(); }
  const float* folded_bias() const { return bias_.data(); }
  int out_h(int in_h) const;
  int out_w(int in_w) const;
  size_t scratch_floats(int in_h, int in_w) const;
  double flops(int in_h, int in_w) const;  // 2 * MACs
  // in: in_c x in_h x in_w; out: out_c x out_h x out_w (must not alias in).
  void run(ConstCHW in, CHW out, float* scratch, int threads) const;
  // out = act(conv(in) + residual), the residual (out's shape) added before the activation in
  // the conv's own epilogue: ResNet-style blocks need no separate add pass. 1x1 stride-1 convs
  // without padding only (std::invalid_argument otherwise).
  void run_residual(ConstCHW in, ConstCHW residual, CHW out, int threads) const;
  // A conv whose output only feeds 1x1 convs, one per slice of `slice` channels (the pose
  // head's six CenterNet heads): outs[i] = tails[i](act(conv(in))[i * slice, (i + 1) * slice)),
  // i < n = out_c / slice. Each slice of a pixel tile goes through its 1x1 while it is in L1, so
  // this conv's own output (4.7 MB for the pose head) is never written or read back. Bit for
  // bit run() into a map, then tails[i].run() on each slice. Needs a dense (groups 1) conv of
  // the blocked path, slice a multiple of 8 and at most 64, an output of 16 pixels at least and
  // 1x1 stride-1 unpadded tails of `slice` input channels (std::invalid_argument otherwise);
  // scratch of scratch_floats().
  void run_pointwise_tails(ConstCHW in, int slice, const Conv2d* tails, const CHW* outs, float* scratch,
                           int threads) const;

 private:
  void check_run(ConstCHW in, CHW out, float* scratch) const;
  Spec spec_;
  std::vector<float> weight_;  // packed; layout private to the implementation
  std::vector<float> bias_;    // out_c (zeros when absent), BN folded
};

// The spec nearly every layer uses: k x k, "same" zero padding (k / 2), the given activation,
// stride and groups. Layers that pad otherwise change pad / pad_mode on the result.
Conv2d::Spec conv_spec(int in_c, int out_c, int k, Act act = Act::None, int stride = 1, int groups = 1);

// Fold BN into a conv's weight [out_c][...] and bias (bias may be empty on input).
void fold_batchnorm(const BatchNormParams& bn, std::vector<float>& weight, std::vector<float>& bias,
                    int out_c);

}  // namespace mmism
