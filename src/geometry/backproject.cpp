#include "src/geometry/backproject.h"

namespace mmism {

void backproject_upright(const float* depth, int w, const int32_t* pixels, int n, const PinholeK& K,
                         const UprightFrame& frame, float* xyz_out, int stride) {
  const double fx = K.fx, fy = K.fy, cx = K.cx, cy = K.cy;
  for (int i = 0; i < n; ++i) {
    const int p = pixels[i];
    const double u = p % w, v = p / w;
    const double d = depth[p];
    const double pc[3] = {(u - cx) * d / fx, (v - cy) * d / fy, d};
    double pu[3];
    frame.camera_to_upright(pc, pu);
    float* o = xyz_out + int64_t(i) * stride;
    o[0] = float(pu[0]);
    o[1] = float(pu[1]);
    o[2] = float(pu[2]);
  }
}

}  // namespace mmism
