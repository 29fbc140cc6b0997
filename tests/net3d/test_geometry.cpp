// Geometry of the 3D branch: upright frame, back-projection, sampling, features, oriented boxes,
// world transforms, point counting and NMS (docs/model.md §8.1-4, §8.9).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "heads/box_nms.h"
#include "heads/box_points.h"
#include "src/geometry/backproject.h"
#include "src/geometry/box_world.h"
#include "src/geometry/oriented_box.h"
#include "src/geometry/point_features.h"
#include "src/geometry/point_sampling.h"
#include "src/geometry/upright_frame.h"

namespace mmism {
namespace {

// camera->world looking along yaw (CCW from +x), pitched down, rolled about the forward axis.
std::array<double, 16> camera_pose(double px, double py, double pz, double yaw, double pitch, double roll) {
  const double fh[3] = {std::cos(yaw), std::sin(yaw), 0};
  double f[3] = {std::cos(pitch) * fh[0], std::cos(pitch) * fh[1], -std::sin(pitch)};
  double r[3] = {f[1], -f[0], 0};  // f x z
  const double rn = std::hypot(r[0], r[1]);
  r[0] /= rn, r[1] /= rn;
  double d[3] = {f[1] * r[2] - f[2] * r[1], f[2] * r[0] - f[0] * r[2], f[0] * r[1] - f[1] * r[0]};
  const double cr = std::cos(roll), sr = std::sin(roll);
  double r2[3], d2[3];
  for (int k = 0; k < 3; ++k) r2[k] = cr * r[k] + sr * d[k], d2[k] = -sr * r[k] + cr * d[k];
  std::array<double, 16> T{};
  for (int k = 0; k < 3; ++k) T[k * 4 + 0] = r2[k], T[k * 4 + 1] = d2[k], T[k * 4 + 2] = f[k];
  T[3] = px, T[7] = py, T[11] = pz, T[15] = 1;
  return T;
}

TEST(UprightFrame, NoPoseFallbackAndAxes) {
  const UprightFrame fr = UprightFrame::from_pose(false, {});
  EXPECT_EQ(fr.zrot, 0.0);
  const double fwd[3] = {0, 0, 2}, down[3] = {0, 1, 0};
  double u[3];
  fr.camera_to_upright(fwd, u);
  EXPECT_NEAR(u[0], 0, 1e-15);
  EXPECT_NEAR(u[1], 2, 1e-15);
  EXPECT_NEAR(u[2], 0, 1e-15);
  fr.camera_to_upright(down, u);
  EXPECT_NEAR(u[2], -1, 1e-15);
}

TEST(UprightFrame, CameraLooksAlongPlusYAndRoundTrips) {
  const auto T = camera_pose(0.3, -1.6, 1.4, 1.3, 0.4, 0.07);
  const UprightFrame fr = UprightFrame::from_pose(true, T);
  const double pc[3] = {0, 0, 2.5};
  double pu[3], back[3];
  fr.camera_to_upright(pc, pu);
  EXPECT_NEAR(pu[0], 0, 1e-12);
  EXPECT_GT(pu[1], 0);
  EXPECT_NEAR(pu[2], 1.4 - 2.5 * std::sin(0.4), 1e-12);  // heights are world z
  fr.upright_to_camera(pu, back);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k], pc[k], 1e-12);
}

TEST(Boxes, WorldBoxSurvivesWorldUprightWorld) {
  const auto T = camera_pose(0.3, -1.6, 1.4, 1.3, 0.4, 0.07);
  const UprightFrame fr = UprightFrame::from_pose(true, T);
  for (double yaw : {0.7, -2.9, 3.1}) {
    WorldBox w;
    w.centroid = {1.2, -0.4, 0.45};
    w.axes = {std::cos(yaw), std::sin(yaw), 0, -std::sin(yaw), std::cos(yaw), 0, 0, 0, 1};
    w.lengths = {0.6, 1.1, 0.9};
    const OrientedBox b = box_from_world(w, fr);
    const WorldBox w2 = box_to_world(b, fr);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(w2.centroid[k], w.centroid[k], 1e-12);
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(w2.axes[k], w.axes[k], 1e-12);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(w2.lengths[k], w.lengths[k]);
    // The upright corners, taken to the world, are the ARKitScenes corners R^T (+-l/2) + c.
    const auto cs = box_corners(b);
    for (int i = 0; i < 8; ++i) {
      const double l[3] = {(i & 1 ? 0.5 : -0.5) * w.lengths[0], (i & 2 ? 0.5 : -0.5) * w.lengths[1],
                           (i & 4 ? 0.5 : -0.5) * w.lengths[2]};
      double expect[3];
      for (int c = 0; c < 3; ++c)
        expect[c] = w.axes[0 * 3 + c] * l[0] + w.axes[1 * 3 + c] * l[1] + w.axes[2 * 3 + c] * l[2] + w.centroid[c];
      double got[3];
      fr.upright_to_world(cs[i].data(), got);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], expect[c], 1e-12);
    }
  }
}

TEST(Backprojection, RenderedPlaneLandsOnPlane) {
  // Render the floor z = 0 seen from a tilted, rolled camera; the points must land on it.
  const int H = 192, W = 256;
  const PinholeK K{212.f, 211.5f, 127.3f, 95.8f};
  const auto T = camera_pose(0.2, -1.9, 1.45, 1.4, 0.5, 0.09);
  std::vector<float> depth(H * W, 0.f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const double dc[3] = {(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0};
      double dz = 0;
      for (int c = 0; c < 3; ++c) dz += T[8 + c] * dc[c];
      const double t = dz < -1e-6 ? -T[11] / dz : 0.0;  // ray parameter = camera z
      depth[v * W + u] = (t > 0 && t < 9.5) ? float(t) : 0.f;
    }
  depth[5] = NAN;
  depth[6] = INFINITY;
  std::vector<int32_t> valid(H * W), sample(20000);
  const int M = valid_pixels(depth.data(), H, W, 0.1f, 10.f, valid.data());
  ASSERT_GT(M, 1000);
  sample_pixels(valid.data(), M, 20000, sample.data());
  std::vector<float> xyz(20000 * 3);
  const UprightFrame fr = UprightFrame::from_pose(true, T);
  backproject_upright(depth.data(), W, sample.data(), 20000, K, fr, xyz.data(), 3);
  for (int i = 0; i < 20000; ++i) ASSERT_NEAR(xyz[i * 3 + 2], 0.0, 2e-5) << i;  // float depth rounding
  // The camera sits above the upright origin.
  const double o[3] = {0, 0, 0};
  double ou[3];
  fr.camera_to_upright(o, ou);
  EXPECT_NEAR(ou[0], 0, 1e-12);
  EXPECT_NEAR(ou[1], 0, 1e-12);
  EXPECT_NEAR(ou[2], 1.45, 1e-12);
}

TEST(Sampling, IntegerIndexRuleAndInvalidValues) {
  const float d[8] = {0.f, NAN, 1.f, INFINITY, 0.1f, 10.f, 5.f, -INFINITY};
  int32_t valid[8], sample[5];
  const int M = valid_pixels(d, 1, 8, 0.1f, 10.f, valid);
  ASSERT_EQ(M, 2);  // 1.0 and 5.0 only: bounds are strict, NaN / inf invalid
  EXPECT_EQ(valid[0], 2);
  EXPECT_EQ(valid[1], 6);
  sample_pixels(valid, M, 5, sample);  // floor(i*2/5) = 0,0,0,1,1
  const int32_t expect[5] = {2, 2, 2, 6, 6};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(sample[i], expect[i]);
}

TEST(Features, ColourAndNumpyPercentile) {
  const uint8_t rgb[6] = {0, 255, 128, 1, 2, 3};
  const int32_t px[2] = {1, 0};
  float out[6];
  colour_features(rgb, px, 2, out, 3);
  EXPECT_EQ(out[0], 1.f / 255.f - 0.5f);
  EXPECT_EQ(out[3], 0.f / 255.f - 0.5f);
  EXPECT_EQ(out[4], 255.f / 255.f - 0.5f);
  EXPECT_EQ(out[5], 128.f / 255.f - 0.5f);
  // np.percentile(np.arange(1, 11), 0.99) = 1.0891 (vi = 0.0891); 20000 values with a spread.
  std::vector<float> v(10);
  for (int i = 0; i < 10; ++i) v[i] = float(10 - i);
  std::vector<double> scratch(20000);
  EXPECT_DOUBLE_EQ(numpy_percentile(v.data(), 10, 1, 0.99, scratch.data()), 1.0891);
  float one = 2.5f;
  EXPECT_EQ(numpy_percentile(&one, 1, 1, 0.99, scratch.data()), 2.5);
}

TEST(Boxes, InsideTestCounterAndNms) {
  std::mt19937 g(2);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  std::vector<float> pts(3 * 20000);
  for (auto& p : pts) p = u(g);
  // points exactly on a face are inside
  pts[0] = 0.5f, pts[1] = 0.f, pts[2] = 0.f;
  BoxPointCounter counter;
  counter.reserve(20000);
  counter.build(pts.data(), 3, 20000);
  for (double h : {0.0, 0.4, -1.3, M_PI}) {
    OrientedBox b;
    b.center = {0.1, -0.2, 0.3};
    b.size = {0.8, 0.5, 0.6};
    b.heading = h;
    const int ref = count_points_in_box_naive(pts.data(), 3, 20000, b);
    EXPECT_GT(ref, 5);
    EXPECT_EQ(counter.count(b, 1 << 30), ref);
    EXPECT_EQ(counter.count(b, 5), 5);
  }
  OrientedBox face;
  face.center = {0, 0, 0};
  face.size = {1.0, 0.2, 0.2};
  EXPECT_GE(count_points_in_box_naive(pts.data(), 3, 1, face), 1);
  // NMS: same class overlap suppressed, other class kept, ties -> lower index first.
  std::vector<DecodedProposal> p(4);
  for (auto& q : p) q.box.size = {1, 1, 1};
  p[1].box.center = {0.05, 0, 0};
  p[2].box.center = {0.05, 0, 0};
  p[2].label = 3;
  p[3].box.center = {5, 0, 0};
  p[0].objectness = 0.5, p[1].objectness = 0.5, p[2].objectness = 0.9, p[3].objectness = 0.1;
  std::vector<int> keep, order;
  std::vector<char> sup;
  std::vector<double> bounds;
  nms_same_class(p.data(), {0, 1, 2, 3}, 0.25, keep, order, sup, bounds);
  EXPECT_EQ(keep, (std::vector<int>{2, 0, 3}));
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, lo2[3] = {0.5, 0, 0}, hi2[3] = {1.5, 1, 1};
  EXPECT_DOUBLE_EQ(aabb_iou(lo, hi, lo2, hi2), 0.5 / 1.5);
  EXPECT_NEAR(wrap_heading(M_PI), M_PI, 1e-15);
  EXPECT_NEAR(wrap_heading(-M_PI), M_PI, 1e-15);
  EXPECT_NEAR(wrap_heading(3 * M_PI / 2), -M_PI / 2, 1e-15);
}

}  // namespace
}  // namespace mmism
