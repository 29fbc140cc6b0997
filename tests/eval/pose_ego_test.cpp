// OKS AP (COCO keypoint protocol), relative pose error and the depth baselines on cases whose
// expected values are worked out by hand in the comments (not taken from the C++ output).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "src/eval/depth_baseline.h"
#include "src/eval/keypoint_ap.h"
#include "src/eval/trajectory_error.h"

using namespace mmism::eval;

namespace {

// A person with all 17 keypoints labelled visible on a 100x100 box (area 10000).
KeypointGt person(const std::string& image, double x0, double y0) {
  KeypointGt g;
  g.image = image;
  for (int k = 0; k < 17; ++k) {
    g.kp[3 * k] = x0 + 5 * k;
    g.kp[3 * k + 1] = y0 + 3 * k;
    g.kp[3 * k + 2] = 2;
  }
  g.bbox = {x0, y0, 100, 100};
  g.area = 10000;
  return g;
}

KeypointDet detection(const KeypointGt& g, double score, double shift_x = 0) {
  KeypointDet d;
  d.image = g.image;
  for (int k = 0; k < 17; ++k) {
    d.kp[3 * k] = g.kp[3 * k] + shift_x;
    d.kp[3 * k + 1] = g.kp[3 * k + 1];
    d.kp[3 * k + 2] = 1;
  }
  d.score = score;
  return d;
}

// Only the nose labelled, so OKS = exp(-d² / (2 · area · (2 · 0.026)²)).
KeypointGt nose_only(const std::string& image) {
  KeypointGt g = person(image, 10, 10);
  for (int k = 1; k < 17; ++k) g.kp[3 * k + 2] = 0;
  return g;
}

Pose4 pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Pose4 p{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p[r * 4 + c] = R(r, c);
    p[r * 4 + 3] = t[r];
  }
  p[15] = 1;
  return p;
}

}  // namespace

TEST(Oks, PerfectIsOneAndShiftFollowsTheFormula) {
  const KeypointGt g = nose_only("a");
  EXPECT_DOUBLE_EQ(oks(g, detection(g, 1)), 1.0);
  // d = 4.2: exp(-17.64 / (2 · 10000 · 0.052²)) = exp(-0.326183) = 0.721673
  EXPECT_NEAR(oks(g, detection(g, 1, 4.2)), 0.721673, 1e-6);
}

TEST(KeypointAp, PerfectDetectionsGiveOne) {
  const std::vector<KeypointGt> gts = {person("a", 0, 0), person("a", 120, 0), person("b", 10, 10)};
  std::vector<KeypointDet> dets;
  for (const auto& g : gts) dets.push_back(detection(g, 0.9));
  const KeypointApResult r = evaluate_keypoints(gts, dets);
  ASSERT_TRUE(r.has_gt);
  EXPECT_EQ(r.gts, 3);
  EXPECT_DOUBLE_EQ(r.ap, 1.0);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.ap75, 1.0);
}

TEST(KeypointAp, ShiftedDetectionPassesOnlyTheLowThresholds) {
  // OKS 0.7217 >= .50 .55 .60 .65 .70 (AP 1 each), < .75 ... .95 (AP 0): AP = 5/10.
  const KeypointGt g = nose_only("a");
  const KeypointApResult r = evaluate_keypoints({g}, {detection(g, 0.9, 4.2)});
  EXPECT_DOUBLE_EQ(r.ap, 0.5);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.ap75, 0.0);
}

TEST(KeypointAp, MissingDetectionHalvesRecall) {
  // 2 people, 1 found: precision 1 up to recall 0.5, so 51 of the 101 recall samples (0 .. .50)
  // score 1 and the rest 0: AP = 51/101 at every threshold.
  const KeypointGt a = person("a", 0, 0), b = person("b", 0, 0);
  const KeypointApResult r = evaluate_keypoints({a, b}, {detection(a, 0.9)});
  EXPECT_NEAR(r.ap, 51.0 / 101.0, 1e-12);
  EXPECT_NEAR(r.ap50, 51.0 / 101.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.recall_at[9], 0.5);
}

TEST(KeypointAp, DuplicateWithHigherScoreButWorseOks) {
  // Detections A (score .9, OKS .7217) and B (score .8, perfect) of one person.
  // Thresholds .50-.70: A is the TP, B an FP after it: precision 1 at recall 1 -> AP 1.
  // Thresholds .75-.95: A is an FP, B the TP at precision 1/2 -> AP 0.5.
  // AP = (5 · 1 + 5 · 0.5) / 10 = 0.75.
  const KeypointGt g = nose_only("a");
  const KeypointApResult r = evaluate_keypoints({g}, {detection(g, 0.9, 4.2), detection(g, 0.8)});
  EXPECT_DOUBLE_EQ(r.ap, 0.75);
  EXPECT_DOUBLE_EQ(r.ap50, 1.0);
  EXPECT_DOUBLE_EQ(r.ap75, 0.5);
}

TEST(KeypointAp, IgnoredPeopleAndEmptyImages) {
  // A person without labelled keypoints is ignored: a detection on it counts neither way, so
  // the one real person found perfectly still gives AP 1. A detection on an image without any
  // person is an FP ranked below the TP: precision stays 1 up to recall 1, AP 1; ranked above
  // it, precision is 1/2 everywhere: AP 0.5.
  KeypointGt ignored = person("b", 0, 0);
  ignored.ignore = true;
  const KeypointGt real = person("a", 0, 0);
  EXPECT_DOUBLE_EQ(evaluate_keypoints({real, ignored}, {detection(real, 0.5), detection(ignored, 0.9)}).ap, 1.0);
  KeypointDet stray = detection(real, 0.4);
  stray.image = "empty";
  EXPECT_DOUBLE_EQ(evaluate_keypoints({real}, {detection(real, 0.5), stray}).ap, 1.0);
  stray.score = 0.6;
  EXPECT_DOUBLE_EQ(evaluate_keypoints({real}, {detection(real, 0.5), stray}).ap, 0.5);
  EXPECT_FALSE(evaluate_keypoints({ignored}, {}).has_gt);
}

TEST(Rpe, KnownMotionAgainstKnownPrediction) {
  // Truth: 0.1 m along x per frame, no rotation. Prediction: 2° about z per frame, standing
  // still. Per pair E = (I, -t) (Rz(2°), 0) -> |t(E)| = 0.1 m, angle 2°. Identity: 0.1 m, 0°.
  RpeAccumulator acc;
  for (int i = 0; i < 4; ++i) {
    auto rz = [](double deg) { return Eigen::AngleAxisd(deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix(); };
    acc.add(pose(Eigen::Matrix3d::Identity(), {0.1 * i, 0, 0}), pose(Eigen::Matrix3d::Identity(), {0.1 * (i + 1), 0, 0}),
            pose(rz(2.0 * i), {0, 0, 0}), pose(rz(2.0 * (i + 1)), {0, 0, 0}));
  }
  EXPECT_EQ(acc.pairs, 4);
  EXPECT_NEAR(acc.mean_trans(), 0.1, 1e-12);
  EXPECT_NEAR(acc.mean_rot_deg(), 2.0, 1e-9);
  EXPECT_NEAR(acc.identity_trans(), 0.1, 1e-12);
  EXPECT_NEAR(acc.identity_rot_deg(), 0.0, 1e-6);
}

TEST(DepthBaseline, RampIsExactInsideAndClampedAtTheBorder) {
  // LiDAR = a ramp 1 + u/100 m along the columns. The grid samples columns 2, 6, ..., 254;
  // bilinear is exact between them, columns 0, 1 take column 2's 1.02 m and column 255 takes
  // column 254's 3.54 m.
  std::vector<float> lidar(256 * 192);
  for (int v = 0; v < 192; ++v)
    for (int u = 0; u < 256; ++u) lidar[v * 256 + u] = 1.0f + u / 100.0f;
  const auto grid = sparse_grid(lidar.data(), 256, 192);
  EXPECT_FLOAT_EQ(grid[0], 1.02f);
  EXPECT_FLOAT_EQ(grid[63], 3.54f);
  const auto bil = upsample_sparse(grid, 256, 192, DepthBaseline::kLidarBilinear);
  for (int u : {0, 1}) EXPECT_FLOAT_EQ(bil[100 * 256 + u], 1.02f);
  for (int u : {2, 3, 100, 131, 254}) EXPECT_NEAR(bil[100 * 256 + u], 1.0f + u / 100.0f, 1e-5) << u;
  EXPECT_FLOAT_EQ(bil[100 * 256 + 255], 3.54f);
  // nearest: column 4 is half-way between samples 2 and 6 and rounds away from zero to 6;
  // column 3 takes 2, column 5 takes 6.
  const auto near = upsample_sparse(grid, 256, 192, DepthBaseline::kLidarNearest);
  EXPECT_FLOAT_EQ(near[3], 1.02f);
  EXPECT_FLOAT_EQ(near[4], 1.06f);
  EXPECT_FLOAT_EQ(near[5], 1.06f);
}

TEST(DepthBaseline, MissingCellsAreFilled) {
  // Bilinear renormalises over the valid cells; a pixel with no valid neighbour cell takes the
  // nearest valid cell within two cells; farther than that it stays 0.
  std::vector<float> grid(kSparseW * kSparseH, 0.f);
  grid[10 * kSparseW + 10] = 2.0f;  // cell (10, 10) at pixel (42, 42)
  const auto bil = upsample_sparse(grid, 256, 192, DepthBaseline::kLidarBilinear);
  EXPECT_FLOAT_EQ(bil[42 * 256 + 42], 2.0f);
  EXPECT_FLOAT_EQ(bil[44 * 256 + 45], 2.0f);  // between cells (10,10) and (11,11): one valid
  EXPECT_FLOAT_EQ(bil[42 * 256 + 50], 2.0f);  // cell (10, 12): two cells away
  EXPECT_FLOAT_EQ(bil[42 * 256 + 62], 0.0f);  // cell (10, 15): too far
  EXPECT_THROW(parse_depth_baseline("bicubic"), std::invalid_argument);
  EXPECT_EQ(parse_depth_baseline("lidar-nearest"), DepthBaseline::kLidarNearest);
}
