// Back-projection of sampled depth pixels into the upright frame (docs/model.md §8.1-2):
// x = (u - cx) d / fx, y = (v - cy) d / fy, z = d with integer pixel coordinates, in float64
// from the float32 depth and intrinsics, then the upright transform, then cast to float32.
#pragma once
#include <cstdint>

#include "src/geometry/upright_frame.h"

namespace mmism {

struct PinholeK {
  float fx = 0, fy = 0, cx = 0, cy = 0;
};

// pixels: n raster indices into a w-wide depth map. xyz_out: n x `stride` floats, the first
// three of each row written.
void backproject_upright(const float* depth, int w, const int32_t* pixels, int n, const PinholeK& K,
                         const UprightFrame& frame, float* xyz_out, int stride);

}  // namespace mmism
