#include "geometry/box_world.h"

#include <cmath>

namespace mmism {

WorldBox box_to_world(const OrientedBox& b, const UprightFrame& frame) {
  WorldBox w;
  double c[3] = {b.center[0], b.center[1], b.center[2]}, p[3];
  frame.upright_to_world(c, p);
  w.centroid = {p[0], p[1], p[2]};
  // Upright -> world is a rotation by -zrot about z: the box yaw becomes heading - zrot.
  const double yaw = b.heading - frame.zrot;
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  w.axes = {cy, sy, 0, -sy, cy, 0, 0, 0, 1};
  w.lengths = b.size;
  return w;
}

OrientedBox box_from_world(const WorldBox& w, const UprightFrame& frame) {
  OrientedBox b;
  double p[3] = {w.centroid[0], w.centroid[1], w.centroid[2]}, u[3];
  frame.world_to_upright(p, u);
  b.center = {u[0], u[1], u[2]};
  b.size = w.lengths;
  b.heading = wrap_heading(std::atan2(w.axes[1], w.axes[0]) + frame.zrot);
  return b;
}

}  // namespace mmism
