// The trainer's photometric error (tools/mmism_train/photometric.py), fused: one pass over each
// image instead of ~35 torch element-wise steps over all of them. Monodepth2's per-pixel
// 0.85·(1 - SSIM)/2 + 0.15·|y - x| on 3x3 windows of 1-pixel reflection-padded images, both terms
// averaged over the channels. Float32, the same operations in the same order as the torch
// composition (this file is compiled without FMA contraction so that they round alike).
#pragma once
#include <cstdint>

namespace mmism::train {

// n images x (c, h, w), compared with targets (b, c, h, w): image i with target i % b.
struct PhotometricShape {
  int64_t n = 0;
  int b = 0, c = 0, h = 0, w = 0;
};

// out (n, 1, h, w) = the error of each image. Needs h, w >= 2 (reflection padding).
void photometric_error(const float* x, const float* y, const PhotometricShape& s, float* out,
                       int threads);

// gx (n, c, h, w) = d(sum of g · out) / dx, for g (n, 1, h, w). The targets take no gradient.
void photometric_error_backward(const float* x, const float* y, const float* g,
                                const PhotometricShape& s, float* gx, int threads);

}  // namespace mmism::train
