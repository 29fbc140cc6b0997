// Channel-wise and element-wise kernels on CHW activations.
#pragma once
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"

namespace mmism {

// Standalone inference BatchNorm (when it cannot be folded), out may alias in.
void batchnorm(const BatchNormParams& bn, ConstCHW in, CHW out, int threads);
// out = a + b (same shape), out may alias a or b.
void add(ConstCHW a, ConstCHW b, CHW out, int threads);
// Channel concat of parts (same h, w) into out (c = sum of parts' c).
void concat_channels(const std::vector<ConstCHW>& parts, CHW out);
// Softmax over channels at each pixel; out may alias in.
void softmax_channels(ConstCHW in, CHW out, int threads);
// Divide each column (all channels at one pixel/point) by max(||.||_2, 1e-12); out may alias in.
// Matches F.normalize(x, p=2, dim=channel).
void l2_normalize_channels(ConstCHW in, CHW out, int threads);
// Mean over H and W per channel: out[c].
void spatial_mean(ConstCHW in, float* out);
// The depth decoder's phase interleave of one output row (heads/depth_head.cpp): orow[2x] =
// (orow[2x] if accumulate) + q0[x] and orow[2x + 1] = (orow[2x + 1] if accumulate) + q1[x] for
// x < w, then the ELU over those 2w values; bit for bit that loop and apply_act(Act::ELU).
void interleave_add_elu_row(float* orow, const float* q0, const float* q1, int w, bool accumulate);

}  // namespace mmism
