// The upright frame of docs/model.md §8.2: world translated so the camera sits above the
// origin and rotated about +z so the camera looks along +y; z stays world height.
//   p_w = R_cw p_c + t,   p_u = Rz(zrot) (p_w - [t_x, t_y, 0]),   zrot = pi/2 - atan2(f_y, f_x)
// with f = R_cw [0,0,1] the viewing direction. Everything here is float64.
#pragma once
#include <array>

namespace mmism {

struct UprightFrame {
  std::array<double, 9> R{};  // camera -> world rotation, row-major
  std::array<double, 3> t{};  // camera centre in world
  double zrot = 0, cos_z = 1, sin_z = 0;

  // From a camera->world pose (row-major 4x4); without one, R = [[1,0,0],[0,0,1],[0,-1,0]], t = 0.
  static UprightFrame from_pose(bool has_pose, const std::array<double, 16>& pose);

  void camera_to_world(const double pc[3], double pw[3]) const;
  void world_to_camera(const double pw[3], double pc[3]) const;
  void world_to_upright(const double pw[3], double pu[3]) const;
  void upright_to_world(const double pu[3], double pw[3]) const;
  void camera_to_upright(const double pc[3], double pu[3]) const {
    double pw[3];
    camera_to_world(pc, pw);
    world_to_upright(pw, pu);
  }
  void upright_to_camera(const double pu[3], double pc[3]) const {
    double pw[3];
    upright_to_world(pu, pw);
    world_to_camera(pw, pc);
  }
};

}  // namespace mmism
