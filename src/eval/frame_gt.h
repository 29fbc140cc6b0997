// Per-frame 3D ground truth (docs/data.md; ARKitScenes data_prepare_online.py, pts_cnt > 20):
// the scene boxes holding more than `min_points` points of the frame's ground-truth depth,
// back-projected at every `stride`-th pixel (u, v = 0, stride, 2·stride, ...), depth > 0 only,
// into world coordinates with the frame's camera->world pose.
#pragma once
#include <array>
#include <vector>

#include "src/io/scene.h"

namespace mmism::eval {

struct FrameCamera {
  int width = 0, height = 0;              // of the depth map
  double fx = 0, fy = 0, cx = 0, cy = 0;  // for that size, pixel centres at integer coordinates
  std::array<double, 16> cam_to_world{};  // row-major 4x4
};

// True when p (world) lies within ±length/2 along each box axis around the centroid (faces
// included).
bool point_in_box(const io::GtBox& b, const std::array<double, 3>& p);

// Number of back-projected points inside each box. `depth_m` is width x height metres.
std::vector<int> count_points_in_boxes(const float* depth_m, const FrameCamera& cam,
                                       const std::vector<io::GtBox>& boxes, int stride = 2);

// Indices into `boxes` with count > min_points.
std::vector<int> boxes_in_frame(const float* depth_m, const FrameCamera& cam,
                                const std::vector<io::GtBox>& boxes, int min_points = 20,
                                int stride = 2);

}  // namespace mmism::eval
