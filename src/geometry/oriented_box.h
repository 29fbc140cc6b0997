// Yaw-only boxes of the upright frame (docs/model.md §8.9): centre, full sizes (dx, dy, dz)
// along the box's own axes, heading = CCW yaw of the box x-axis about +z. Float64 helpers.
#pragma once
#include <array>
#include <cmath>

namespace mmism {

struct OrientedBox {
  std::array<double, 3> center{}, size{};
  double heading = 0;
};

// An angle wrapped to (-pi, pi].
double wrap_heading(double angle);

// The 8 corners R(heading) (+-dx/2, +-dy/2, +-dz/2) + centre.
std::array<std::array<double, 3>, 8> box_corners(const OrientedBox& b);

// Axis-aligned bounds of the 8 corners: lo (x, y, z) and hi (x, y, z).
void box_corner_bounds(const OrientedBox& b, double lo[3], double hi[3]);

// Precomputed inside test: p is inside when its coordinates along the box's rotated axes,
// relative to the centre, lie within +-size/2 (faces included).
struct BoxInsideTest {
  explicit BoxInsideTest(const OrientedBox& b);
  bool inside(double x, double y, double z) const {
    const double dx = x - cx, dy = y - cy, dz = z - cz;
    const double lx = c * dx + s * dy, ly = c * dy - s * dx;  // as det3d.py
    return std::abs(lx) <= hx && std::abs(ly) <= hy && std::abs(dz) <= hz;
  }
  double cx, cy, cz, c, s, hx, hy, hz;
};

}  // namespace mmism
