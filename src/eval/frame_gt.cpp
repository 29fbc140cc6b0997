#include "src/eval/frame_gt.h"

#include <cmath>

namespace mmism::eval {

bool point_in_box(const io::GtBox& b, const std::array<double, 3>& p) {
  const double d[3] = {p[0] - b.centroid[0], p[1] - b.centroid[1], p[2] - b.centroid[2]};
  for (int k = 0; k < 3; ++k) {
    const double along = b.axes[k * 3] * d[0] + b.axes[k * 3 + 1] * d[1] + b.axes[k * 3 + 2] * d[2];
    if (!(std::fabs(along) <= b.lengths[k] / 2)) return false;
  }
  return true;
}

std::vector<int> count_points_in_boxes(const float* depth_m, const FrameCamera& cam,
                                       const std::vector<io::GtBox>& boxes, int stride) {
  std::vector<int> counts(boxes.size(), 0);
  if (boxes.empty() || stride < 1) return counts;
  const auto& T = cam.cam_to_world;
  for (int v = 0; v < cam.height; v += stride) {
    for (int u = 0; u < cam.width; u += stride) {
      const double d = depth_m[static_cast<size_t>(v) * cam.width + u];
      if (!(d > 0) || !std::isfinite(d)) continue;
      const double xc = (u - cam.cx) * d / cam.fx, yc = (v - cam.cy) * d / cam.fy, zc = d;
      const std::array<double, 3> p = {T[0] * xc + T[1] * yc + T[2] * zc + T[3],
                                       T[4] * xc + T[5] * yc + T[6] * zc + T[7],
                                       T[8] * xc + T[9] * yc + T[10] * zc + T[11]};
      for (size_t i = 0; i < boxes.size(); ++i)
        if (point_in_box(boxes[i], p)) ++counts[i];
    }
  }
  return counts;
}

std::vector<int> boxes_in_frame(const float* depth_m, const FrameCamera& cam,
                                const std::vector<io::GtBox>& boxes, int min_points, int stride) {
  const std::vector<int> counts = count_points_in_boxes(depth_m, cam, boxes, stride);
  std::vector<int> keep;
  for (size_t i = 0; i < counts.size(); ++i)
    if (counts[i] > min_points) keep.push_back(static_cast<int>(i));
  return keep;
}

}  // namespace mmism::eval
