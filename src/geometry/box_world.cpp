#include "src/geometry/box_world.h"

#include <cmath>

namespace mmism {

WorldBox box_to_world(const OrientedBox& b, const UprightFrame& frame) {
  WorldBox w;
  const double ctr[3] = {b.center[0], b.center[1], b.center[2]};
  double p[3];
  frame.upright_to_world(ctr, p);
  w.centroid = {p[0], p[1], p[2]};
  // Box axes (cos h, sin h, 0), (-sin h, cos h, 0), (0, 0, 1) rotated upright -> world,
  // (x, y, z) -> (c x + s y, -s x + c y, z), as det3d.py box_to_world.
  const double ch = std::cos(b.heading), sh = std::sin(b.heading);
  const double a[3][3] = {{ch, sh, 0.0}, {-sh, ch, 0.0}, {0.0, 0.0, 1.0}};
  const double c = frame.cos_z, s = frame.sin_z;
  for (int i = 0; i < 3; ++i) {
    w.axes[i * 3 + 0] = c * a[i][0] + s * a[i][1];
    w.axes[i * 3 + 1] = -s * a[i][0] + c * a[i][1];
    w.axes[i * 3 + 2] = a[i][2];
  }
  w.lengths = b.size;
  return w;
}

OrientedBox box_from_world(const WorldBox& w, const UprightFrame& frame) {
  OrientedBox b;
  double p[3] = {w.centroid[0], w.centroid[1], w.centroid[2]}, u[3];
  frame.world_to_upright(p, u);
  b.center = {u[0], u[1], u[2]};
  b.size = w.lengths;
  // Axis 0 rotated world -> upright, as det3d.py world_box_to_upright.
  const double ax = frame.cos_z * w.axes[0] - frame.sin_z * w.axes[1];
  const double ay = frame.sin_z * w.axes[0] + frame.cos_z * w.axes[1];
  b.heading = std::atan2(ay, ax);
  return b;
}

}  // namespace mmism
