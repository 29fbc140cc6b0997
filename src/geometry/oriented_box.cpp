#include "src/geometry/oriented_box.h"

#include <algorithm>
#include <cmath>

namespace mmism {

double wrap_heading(double a) {
  // As det3d.py: fmod(a + pi, 2pi), <= 0 -> + 2pi, then - pi.
  double h = std::fmod(a + M_PI, 2.0 * M_PI);
  if (h <= 0.0) h += 2.0 * M_PI;
  return h - M_PI;
}

std::array<std::array<double, 3>, 8> box_corners(const OrientedBox& b) {
  const double c = std::cos(b.heading), s = std::sin(b.heading);
  const double hx = b.size[0] * 0.5, hy = b.size[1] * 0.5, hz = b.size[2] * 0.5;
  std::array<std::array<double, 3>, 8> out;
  for (int i = 0; i < 8; ++i) {
    const double lx = (i & 1) ? hx : -hx, ly = (i & 2) ? hy : -hy, lz = (i & 4) ? hz : -hz;
    // det3d.py box_bounds: x = cx + (c*lx - s*ly), y = cy + (s*lx + c*ly), z = cz + lz.
    out[i] = {b.center[0] + (c * lx - s * ly), b.center[1] + (s * lx + c * ly), b.center[2] + lz};
  }
  return out;
}

void box_corner_bounds(const OrientedBox& b, double lo[3], double hi[3]) {
  const auto cs = box_corners(b);
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = cs[0][k];
  for (int i = 1; i < 8; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], cs[i][k]);
      hi[k] = std::max(hi[k], cs[i][k]);
    }
}

BoxInsideTest::BoxInsideTest(const OrientedBox& b)
    : cx(b.center[0]), cy(b.center[1]), cz(b.center[2]), c(std::cos(b.heading)),
      s(std::sin(b.heading)), hx(b.size[0] / 2), hy(b.size[1] / 2), hz(b.size[2] / 2) {}

}  // namespace mmism
