#include "src/geometry/upright_frame.h"

#include <cmath>

namespace mmism {

UprightFrame UprightFrame::from_pose(bool has_pose, const std::array<double, 16>& pose) {
  UprightFrame f;
  if (has_pose) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) f.R[r * 3 + c] = pose[r * 4 + c];
      f.t[r] = pose[r * 4 + 3];
    }
  } else {
    f.R = {1, 0, 0, 0, 0, 1, 0, -1, 0};
    f.t = {0, 0, 0};
  }
  // Viewing direction = third column of R.
  const double heading = std::atan2(f.R[5], f.R[2]);
  f.zrot = M_PI / 2 - heading;
  f.cos_z = std::cos(f.zrot);
  f.sin_z = std::sin(f.zrot);
  return f;
}

void UprightFrame::camera_to_world(const double pc[3], double pw[3]) const {
  for (int r = 0; r < 3; ++r)
    pw[r] = ((R[r * 3 + 0] * pc[0] + R[r * 3 + 1] * pc[1]) + R[r * 3 + 2] * pc[2]) + t[r];
}

void UprightFrame::world_to_camera(const double pw[3], double pc[3]) const {
  const double d[3] = {pw[0] - t[0], pw[1] - t[1], pw[2] - t[2]};
  for (int c = 0; c < 3; ++c) pc[c] = (R[0 * 3 + c] * d[0] + R[1 * 3 + c] * d[1]) + R[2 * 3 + c] * d[2];
}

void UprightFrame::world_to_upright(const double pw[3], double pu[3]) const {
  const double x = pw[0] - t[0], y = pw[1] - t[1];
  pu[0] = cos_z * x - sin_z * y;
  pu[1] = sin_z * x + cos_z * y;
  pu[2] = pw[2];
}

void UprightFrame::upright_to_world(const double pu[3], double pw[3]) const {
  pw[0] = (cos_z * pu[0] + sin_z * pu[1]) + t[0];
  pw[1] = (-sin_z * pu[0] + cos_z * pu[1]) + t[1];
  pw[2] = pu[2];
}

}  // namespace mmism
