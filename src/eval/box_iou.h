// Oriented 3D IoU of ARKitScenes boxes (docs/data.md, eval_utils.py / box_utils.py): the
// bird's-eye footprints intersected by Sutherland–Hodgman clipping, times the z overlap.
#pragma once
#include <vector>

#include "src/io/scene.h"

namespace mmism::eval {

struct Point2 {
  double x = 0, y = 0;
};

// Clips `subject` by the convex polygon `clip`; both counter-clockwise. Points on a clip edge
// count as inside, so touching or identical polygons keep their common boundary.
std::vector<Point2> clip_polygon(const std::vector<Point2>& subject, const std::vector<Point2>& clip);
double polygon_area(const std::vector<Point2>& poly);  // |shoelace|

// Footprint: the 4 corners spanned by the two most horizontal box axes, counter-clockwise.
// (The annotation contract has axis 2 vertical; the vertical axis is found, not assumed.)
std::vector<Point2> box_footprint(const io::GtBox& b);
void box_z_range(const io::GtBox& b, double* zmin, double* zmax);  // over the 8 corners
double box_volume(const io::GtBox& b);                              // product of the lengths

// inter = area(footprint_a ∩ footprint_b) · overlap(z); IoU = inter / (vol_a + vol_b − inter).
double box_iou_3d(const io::GtBox& a, const io::GtBox& b);

}  // namespace mmism::eval
