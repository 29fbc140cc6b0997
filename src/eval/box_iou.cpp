#include "src/eval/box_iou.h"

#include <algorithm>
#include <cmath>

namespace mmism::eval {
namespace {

// > 0 when p lies left of the directed edge a->b (inside for a counter-clockwise polygon).
double side(const Point2& a, const Point2& b, const Point2& p) {
  return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

double signed_area(const std::vector<Point2>& p) {
  double s = 0;
  for (size_t i = 0, n = p.size(); i < n; ++i) {
    const Point2& a = p[i];
    const Point2& b = p[(i + 1) % n];
    s += a.x * b.y - b.x * a.y;
  }
  return 0.5 * s;
}

}  // namespace

std::vector<Point2> clip_polygon(const std::vector<Point2>& subject, const std::vector<Point2>& clip) {
  std::vector<Point2> out = subject, in;
  for (size_t e = 0; e < clip.size() && !out.empty(); ++e) {
    const Point2& a = clip[e];
    const Point2& b = clip[(e + 1) % clip.size()];
    in.swap(out);
    out.clear();
    for (size_t i = 0; i < in.size(); ++i) {
      const Point2& s = in[(i + in.size() - 1) % in.size()];
      const Point2& p = in[i];
      const double ds = side(a, b, s), dp = side(a, b, p);
      const bool s_in = ds >= 0, p_in = dp >= 0;
      // The crossing point from the signed distances: exact for vertices on the line, and
      // never divides by zero (it is computed only when the two sides differ in sign).
      auto crossing = [&] {
        const double t = ds / (ds - dp);
        return Point2{s.x + t * (p.x - s.x), s.y + t * (p.y - s.y)};
      };
      if (p_in) {
        if (!s_in) out.push_back(crossing());
        out.push_back(p);
      } else if (s_in) {
        out.push_back(crossing());
      }
    }
  }
  return out;
}

double polygon_area(const std::vector<Point2>& poly) {
  return poly.size() < 3 ? 0.0 : std::fabs(signed_area(poly));
}

namespace {
int vertical_axis(const io::GtBox& b) {
  int v = 2;
  for (int k = 0; k < 3; ++k)
    if (std::fabs(b.axes[k * 3 + 2]) > std::fabs(b.axes[v * 3 + 2])) v = k;
  return v;
}
}  // namespace

std::vector<Point2> box_footprint(const io::GtBox& b) {
  const int v = vertical_axis(b);
  const int i = v == 0 ? 1 : 0, j = v == 2 ? 1 : 2;
  const double ax = b.axes[i * 3] * b.lengths[i] / 2, ay = b.axes[i * 3 + 1] * b.lengths[i] / 2;
  const double bx = b.axes[j * 3] * b.lengths[j] / 2, by = b.axes[j * 3 + 1] * b.lengths[j] / 2;
  const double cx = b.centroid[0], cy = b.centroid[1];
  std::vector<Point2> p = {{cx + ax + bx, cy + ay + by},
                           {cx - ax + bx, cy - ay + by},
                           {cx - ax - bx, cy - ay - by},
                           {cx + ax - bx, cy + ay - by}};
  if (signed_area(p) < 0) std::reverse(p.begin(), p.end());
  return p;
}

void box_z_range(const io::GtBox& b, double* zmin, double* zmax) {
  double ext = 0;  // half extent along world z of the 8 corners
  for (int k = 0; k < 3; ++k) ext += std::fabs(b.axes[k * 3 + 2]) * b.lengths[k] / 2;
  *zmin = b.centroid[2] - ext;
  *zmax = b.centroid[2] + ext;
}

double box_volume(const io::GtBox& b) { return b.lengths[0] * b.lengths[1] * b.lengths[2]; }

double box_iou_3d(const io::GtBox& a, const io::GtBox& b) {
  double za0, za1, zb0, zb1;
  box_z_range(a, &za0, &za1);
  box_z_range(b, &zb0, &zb1);
  const double dz = std::min(za1, zb1) - std::max(za0, zb0);
  if (dz <= 0) return 0.0;
  const double area = polygon_area(clip_polygon(box_footprint(a), box_footprint(b)));
  const double inter = area * dz;
  const double uni = box_volume(a) + box_volume(b) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace mmism::eval
