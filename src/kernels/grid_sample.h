// Bilinear sampling of a C x H x W map at n points given in input pixel coordinates
// (x in [0, W-1] is pixel centres), border clamp: coordinates are clamped to [0, W-1] x [0, H-1]
// before interpolation. Equals F.grid_sample(mode="bilinear", padding_mode="border",
// align_corners=True) with grid = 2*x/(W-1) - 1. out is C x n (channel-major).
#pragma once
#include "src/runtime/tensor.h"

namespace mmism {

void grid_sample_bilinear_border(ConstCHW in, const float* x, const float* y, int n, float* out,
                                 int threads);

}  // namespace mmism
