// Metrics on hand-made cases with answers worked out by hand (in the comments).
#include <gtest/gtest.h>

#include <cmath>

#include "src/eval/average_precision.h"
#include "src/eval/box_iou.h"
#include "src/eval/depth_metrics.h"
#include "src/eval/frame_gt.h"
#include "src/eval/label_metrics.h"

using namespace mmism;
using namespace mmism::eval;

namespace {

io::GtBox box(double x, double y, double z, double lx, double ly, double lz, double yaw = 0,
              const std::string& label = "chair") {
  io::GtBox b;
  b.label = label;
  b.centroid = {x, y, z};
  b.lengths = {lx, ly, lz};
  const double c = std::cos(yaw), s = std::sin(yaw);
  b.axes = {c, s, 0, -s, c, 0, 0, 0, 1};
  return b;
}
ScoredBox det(const std::string& img, float score, const io::GtBox& b) { return {img, score, b}; }

}  // namespace

// ---- IoU ----------------------------------------------------------------------------------------

TEST(BoxIou, IdenticalDisjointAndShifted) {
  const io::GtBox a = box(1, 2, 0.5, 1, 1, 1);
  EXPECT_DOUBLE_EQ(box_iou_3d(a, a), 1.0);
  EXPECT_EQ(box_iou_3d(a, box(3, 2, 0.5, 1, 1, 1)), 0.0);        // apart in x
  EXPECT_EQ(box_iou_3d(a, box(1, 2, 2.5, 1, 1, 1)), 0.0);        // apart in z
  EXPECT_NEAR(box_iou_3d(a, box(2, 2, 0.5, 1, 1, 1)), 0.0, 1e-12);  // touching faces
  // unit cubes shifted by s along x: IoU = (1 − s) / (1 + s)
  for (double s : {0.1, 0.3, 0.59, 0.61, 0.9})
    EXPECT_NEAR(box_iou_3d(a, box(1 + s, 2, 0.5, 1, 1, 1)), (1 - s) / (1 + s), 1e-12) << s;
  // shift in x and y by 0.5 each: inter = 0.25, union = 1.75 -> 1/7
  EXPECT_NEAR(box_iou_3d(a, box(1.5, 2.5, 0.5, 1, 1, 1)), 1.0 / 7.0, 1e-12);
  // shift in z by 0.5: 0.5 / 1.5
  EXPECT_NEAR(box_iou_3d(a, box(1, 2, 1.0, 1, 1, 1)), 1.0 / 3.0, 1e-12);
  // a box inside another: vol ratio
  EXPECT_NEAR(box_iou_3d(box(0, 0, 0, 2, 2, 2), box(0.2, -0.3, 0.1, 1, 1, 1)), 1.0 / 8.0, 1e-12);
}

TEST(BoxIou, RotatedBoxes) {
  // a 1 x 1 square box rotated 90° about z is the same box
  const io::GtBox sq = box(0.3, -0.2, 1, 1, 1, 2);
  EXPECT_NEAR(box_iou_3d(sq, box(0.3, -0.2, 1, 1, 1, 2, M_PI / 2)), 1.0, 1e-12);
  // a 2 x 1 box rotated 180° too, rotated 90° about its centre: a 1 x 1 centre square in common:
  // inter = 1·h, union = 2h + 2h − h = 3h -> 1/3
  const io::GtBox rect = box(0, 0, 0, 2, 1, 1);
  EXPECT_NEAR(box_iou_3d(rect, box(0, 0, 0, 2, 1, 1, M_PI)), 1.0, 1e-12);
  EXPECT_NEAR(box_iou_3d(rect, box(0, 0, 0, 2, 1, 1, M_PI / 2)), 1.0 / 3.0, 1e-12);
  // unit square vs the same square rotated 45°: the intersection is a regular octagon with
  // inradius 1/2, area 8·r²·tan(π/8) = 2·(√2 − 1) ≈ 0.828427; same height h, so
  // IoU = 2(√2−1) / (2 − 2(√2−1)) = 2(√2−1) / (2√2(√2−1)) = 1/√2 ≈ 0.707107
  const double iou45 = box_iou_3d(sq, box(0.3, -0.2, 1, 1, 1, 2, M_PI / 4));
  EXPECT_NEAR(iou45, 1.0 / std::sqrt(2.0), 1e-12);
  const auto inter = clip_polygon(box_footprint(box(0, 0, 0, 1, 1, 1, M_PI / 4)), box_footprint(box(0, 0, 0, 1, 1, 1)));
  EXPECT_EQ(inter.size(), 8u);
  EXPECT_NEAR(polygon_area(inter), 2 * (std::sqrt(2.0) - 1), 1e-12);
  // symmetric
  EXPECT_NEAR(box_iou_3d(box(0.3, -0.2, 1, 1, 1, 2, M_PI / 4), sq), iou45, 1e-12);
}

TEST(BoxIou, ClippingBasics) {
  const std::vector<Point2> a = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  const std::vector<Point2> b = {{1, 1}, {3, 1}, {3, 3}, {1, 3}};
  EXPECT_NEAR(polygon_area(clip_polygon(a, b)), 1.0, 1e-12);
  EXPECT_NEAR(polygon_area(clip_polygon(a, a)), 4.0, 1e-12);
  const std::vector<Point2> far = {{5, 5}, {6, 5}, {6, 6}, {5, 6}};
  EXPECT_EQ(polygon_area(clip_polygon(a, far)), 0.0);
  // footprints come out counter-clockwise whatever the axes' handedness
  io::GtBox mirrored = box(0, 0, 0, 1, 2, 1);
  mirrored.axes = {0, 1, 0, 1, 0, 0, 0, 0, 1};  // rows swapped: det −1
  EXPECT_NEAR(box_iou_3d(mirrored, box(0, 0, 0, 2, 1, 1)), 1.0, 1e-12);
}

// ---- AP -----------------------------------------------------------------------------------------

TEST(VocAp, AllPointEnvelope) {
  // rec .5 .5 1, prec 1 .5 2/3: envelope 1 .667 .667 -> .5·1 + .5·(2/3) = 5/6
  EXPECT_NEAR(voc_ap({0.5, 0.5, 1.0}, {1.0, 0.5, 2.0 / 3.0}), 5.0 / 6.0, 1e-12);
  EXPECT_NEAR(voc_ap({1.0}, {1.0}), 1.0, 1e-12);
  EXPECT_NEAR(voc_ap({}, {}), 0.0, 1e-12);
  // rec .25 .5, prec 1 1 -> 0.5 (the rest of the recall axis has precision 0)
  EXPECT_NEAR(voc_ap({0.25, 0.5}, {1, 1}), 0.5, 1e-12);
}

TEST(AveragePrecision, PerfectDetectionsGiveOne) {
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["f1"] = {box(0, 0, 0.5, 1, 1, 1), box(3, 0, 0.5, 1, 1, 1)};
  gt["f2"] = {box(0, 2, 0.5, 1, 1, 1)};
  std::vector<ScoredBox> d = {det("f1", 0.9f, gt["f1"][0]), det("f1", 0.5f, gt["f1"][1]),
                              det("f2", 0.7f, gt["f2"][0])};
  const ApResult r = average_precision(d, gt);
  EXPECT_EQ(r.npos, 3);
  EXPECT_EQ(r.tp, 3);
  EXPECT_DOUBLE_EQ(r.ap, 1.0);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
}

TEST(AveragePrecision, ThresholdIsStrictAndShiftsBelowAboveIt) {
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["f"] = {box(0, 0, 0.5, 1, 1, 1)};
  // shift 0.59: IoU = 0.41/1.59 = 0.258 > 0.25 -> TP, AP 1
  EXPECT_DOUBLE_EQ(average_precision({det("f", 1, box(0.59, 0, 0.5, 1, 1, 1))}, gt).ap, 1.0);
  // shift 0.61: IoU = 0.39/1.61 = 0.242 -> FP, AP 0
  EXPECT_DOUBLE_EQ(average_precision({det("f", 1, box(0.61, 0, 0.5, 1, 1, 1))}, gt).ap, 0.0);
  // exactly 0.25 (a quarter-height box inside the unit cube: 0.25 / 1, all dyadic): FP
  EXPECT_DOUBLE_EQ(box_iou_3d(gt["f"][0], box(0, 0, 0.125, 1, 1, 0.25)), 0.25);
  EXPECT_DOUBLE_EQ(average_precision({det("f", 1, box(0, 0, 0.125, 1, 1, 0.25))}, gt).ap, 0.0);
}

TEST(AveragePrecision, DuplicatesAreFalsePositives) {
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["f"] = {box(0, 0, 0.5, 1, 1, 1), box(5, 0, 0.5, 1, 1, 1)};
  // 0.9 TP (g1), 0.8 duplicate of g1 -> FP, 0.7 TP (g2):
  // rec .5 .5 1, prec 1 .5 2/3 -> AP = .5·1 + .5·2/3 = 5/6
  const std::vector<ScoredBox> d = {det("f", 0.8f, box(0.05, 0, 0.5, 1, 1, 1)),
                                    det("f", 0.9f, gt["f"][0]), det("f", 0.7f, gt["f"][1])};
  const ApResult r = average_precision(d, gt);
  EXPECT_EQ(r.tp, 2);
  EXPECT_EQ(r.ndet, 3);
  EXPECT_NEAR(r.ap, 5.0 / 6.0, 1e-12);
}

TEST(AveragePrecision, MissingDetectionsLowerRecall) {
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["a"] = {box(0, 0, 0.5, 1, 1, 1), box(2, 0, 0.5, 1, 1, 1)};
  gt["b"] = {box(0, 0, 0.5, 1, 1, 1), box(4, 4, 0.5, 1, 1, 1)};
  // 2 of 4 found, both first: rec .25 .5, prec 1 1 -> AP = 0.25·1 + 0.25·1 = 0.5
  const ApResult r = average_precision({det("a", 0.9f, gt["a"][1]), det("b", 0.8f, gt["b"][0])}, gt);
  EXPECT_DOUBLE_EQ(r.recall, 0.5);
  EXPECT_NEAR(r.ap, 0.5, 1e-12);
  // an FP ranked first: rec 0 .5 1 over 2 GT, prec 0 .5 2/3 -> envelope 2/3 everywhere -> 2/3
  std::map<std::string, std::vector<io::GtBox>> g2;
  g2["a"] = {box(0, 0, 0.5, 1, 1, 1), box(2, 0, 0.5, 1, 1, 1)};
  const ApResult r2 = average_precision(
      {det("a", 0.9f, box(9, 9, 0.5, 1, 1, 1)), det("a", 0.8f, g2["a"][0]), det("a", 0.7f, g2["a"][1])}, g2);
  EXPECT_NEAR(r2.ap, 2.0 / 3.0, 1e-12);
}

TEST(AveragePrecision, ImagesAreKeptApartAndEmptyImagesGiveFalsePositives) {
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["a"] = {box(0, 0, 0.5, 1, 1, 1)};
  // the right box in the wrong image (ranked first) is an FP: rec 0, 1; prec 0, 1/2 -> AP 0.5
  const ApResult r = average_precision({det("b", 0.9f, gt["a"][0]), det("a", 0.5f, gt["a"][0])}, gt);
  EXPECT_EQ(r.tp, 1);
  EXPECT_NEAR(r.ap, 0.5, 1e-12);
}

TEST(AveragePrecision, VocRuleBestOverlapAlreadyTakenIsFalsePositive) {
  // Two GT boxes; the second detection overlaps g1 best (already matched) and g2 above the
  // threshold: eval_utils.py counts it as an FP (it only looks at the best-overlap box).
  std::map<std::string, std::vector<io::GtBox>> gt;
  gt["f"] = {box(0, 0, 0.5, 1, 1, 1), box(0.7, 0, 0.5, 1, 1, 1)};
  const io::GtBox between = box(0.3, 0, 0.5, 1, 1, 1);  // IoU 0.7/1.3 with g1, 0.6/1.4 with g2
  const ApResult r = average_precision({det("f", 0.9f, gt["f"][0]), det("f", 0.8f, between)}, gt);
  EXPECT_EQ(r.tp, 1);
}

TEST(EvaluateDetections, MeanOverClassesWithGroundTruth) {
  std::vector<ScoredBox> gts = {{"f", 1, box(0, 0, 0.5, 1, 1, 1, 0, "chair")},
                                {"f", 1, box(3, 0, 0.5, 1, 1, 1, 0, "table")},
                                {"f", 1, box(6, 0, 0.5, 1, 1, 1, 0, "table")},
                                {"f", 1, box(9, 0, 0.5, 1, 1, 1, 0, "unknown_thing")}};
  std::vector<ScoredBox> dets = {{"f", 0.9f, box(0, 0, 0.5, 1, 1, 1, 0, "chair")},
                                 {"f", 0.9f, box(3, 0, 0.5, 1, 1, 1, 0, "table")},
                                 {"f", 0.8f, box(20, 0, 0.5, 1, 1, 1, 0, "bed")},
                                 // a chair box on the table's place is not a table TP
                                 {"f", 0.7f, box(6, 0, 0.5, 1, 1, 1, 0, "chair")}};
  const DetectionResult r = evaluate_detections(dets, gts, arkitscenes_classes());
  ASSERT_EQ(r.per_class.size(), 17u);
  EXPECT_EQ(r.classes_with_gt, 2);
  const ApResult& chair = r.per_class[13];
  const ApResult& table = r.per_class[14];
  EXPECT_EQ(r.classes[13], "chair");
  EXPECT_DOUBLE_EQ(chair.ap, 1.0);    // TP then FP: rec 1 1, prec 1 .5 -> 1
  EXPECT_DOUBLE_EQ(table.ap, 0.5);    // 1 of 2
  EXPECT_DOUBLE_EQ(r.map, 0.75);      // bed (no GT) left out
  EXPECT_EQ(r.per_class[4].ndet, 1);  // bed
  EXPECT_EQ(r.per_class[4].npos, 0);
}

// ---- per-frame ground truth ----------------------------------------------------------------------

TEST(FrameGt, MoreThanTwentyPointsAtEverySecondPixelFacesIncluded) {
  // fx = fy = 1, cx = cy = 0, depth 1: pixel (u, v) -> camera point (u, v, 1), identity pose
  const int W = 40, H = 30;
  FrameCamera cam;
  cam.width = W;
  cam.height = H;
  cam.fx = cam.fy = 1;
  cam.cx = cam.cy = 0;
  cam.cam_to_world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::vector<float> depth(W * H, 0.f);
  for (int v = 0; v <= 10; ++v)
    for (int u = 0; u <= 10; ++u) depth[v * W + u] = 1.0f;
  // Box x, y in [0, 8], z in [0, 2]: sampled u, v ∈ {0,2,4,6,8} -> 25 points, 16 of them on
  // the faces x=0, x=8, y=0 or y=8 (9 strictly inside).
  const io::GtBox b25 = box(4, 4, 1, 8, 8, 2);
  // x in [0, 8], y in [0, 6]: 5 x 4 = 20 points -> not more than 20
  const io::GtBox b20 = box(4, 3, 1, 8, 6, 2);
  // x in [0, 10], y in [0, 6]: 6 x 4 = 24 points
  const io::GtBox b24 = box(5, 3, 1, 10, 6, 2);
  // depth only at odd pixels is never sampled
  const io::GtBox odd = box(21, 21, 1, 2.5, 2.5, 2);
  depth[21 * W + 21] = 1.0f;
  // behind the camera / wrong z: nothing
  const io::GtBox deep = box(4, 4, 5, 8, 8, 2);
  const std::vector<io::GtBox> boxes = {b25, b20, b24, odd, deep};
  const auto counts = count_points_in_boxes(depth.data(), cam, boxes, 2);
  EXPECT_EQ(counts, (std::vector<int>{25, 20, 24, 0, 0}));
  EXPECT_EQ(boxes_in_frame(depth.data(), cam, boxes, 20, 2), (std::vector<int>{0, 2}));
  // with a pose: camera moved by (+100, 0, 0) and the boxes with it
  cam.cam_to_world[3] = 100;
  std::vector<io::GtBox> moved = boxes;
  for (auto& b : moved) b.centroid[0] += 100;
  EXPECT_EQ(count_points_in_boxes(depth.data(), cam, moved, 2), counts);
  EXPECT_EQ(count_points_in_boxes(depth.data(), cam, boxes, 2), (std::vector<int>{0, 0, 0, 0, 0}));
}

TEST(FrameGt, RotatedBoxAndRotatedCamera) {
  // camera looking along world +y (x right = world +x, y down = world −z, z forward = world +y),
  // at (0, 0, 1); pixel centre (cx, cy) at depth 3 -> world (0, 3, 1)
  FrameCamera cam;
  cam.width = 8;
  cam.height = 6;
  cam.fx = cam.fy = 100;
  cam.cx = 4;
  cam.cy = 2;
  cam.cam_to_world = {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1, 0, 0, 0, 1};
  std::vector<float> depth(8 * 6, 0.f);
  depth[2 * 8 + 4] = 3.f;
  EXPECT_EQ(count_points_in_boxes(depth.data(), cam, {box(0, 3, 1, 0.1, 0.1, 0.1, 0.7)}, 2),
            std::vector<int>{1});
  EXPECT_EQ(count_points_in_boxes(depth.data(), cam, {box(0, 3, 1.2, 0.1, 0.1, 0.1)}, 2),
            std::vector<int>{0});
  // point_in_box along rotated axes: a 2 x 0.2 box at 45°, point at distance 0.9 along its axis
  const io::GtBox r = box(0, 0, 0, 2, 0.2, 0.2, M_PI / 4);
  const double s = 0.9 / std::sqrt(2.0);
  EXPECT_TRUE(point_in_box(r, {s, s, 0}));
  EXPECT_FALSE(point_in_box(r, {s, -s, 0}));
  EXPECT_TRUE(point_in_box(box(0, 0, 0, 2, 2, 2), {1, 1, 1}));  // corner counts
}

// ---- depth and labels ----------------------------------------------------------------------------

TEST(DepthMetrics, KnownArrays) {
  // valid GT 1, 2, 4 (0 ignored); pred 1.1, 2, 2:
  // AbsRel = (0.1/1 + 0 + 2/4)/3 = 0.2; RMS = sqrt((0.01 + 0 + 4)/3); δ: 1.1 yes, 1 yes, 2 no -> 2/3
  const float gt[4] = {1, 2, 4, 0}, pred[4] = {1.1f, 2, 2, 5};
  DepthAccumulator acc;
  acc.add(pred, gt, 4);
  const DepthMetrics m = acc.result();
  EXPECT_EQ(m.pixels, 3);
  EXPECT_NEAR(m.abs_rel, (0.1f / 1 + 0.0 + 0.5) / 3, 1e-7);
  EXPECT_NEAR(m.rms, std::sqrt((std::pow(1.1f - 1.0, 2) + 4.0) / 3), 1e-7);
  EXPECT_NEAR(m.delta1, 2.0 / 3.0, 1e-12);
  // pooled over calls; a zero prediction is an error of |0 − g|/g = 1 and never within δ
  const float gt2[2] = {2, 1}, pred2[2] = {0, 1.24f};
  acc.add(pred2, gt2, 2);
  const DepthMetrics m2 = acc.result();
  EXPECT_EQ(m2.pixels, 5);
  EXPECT_NEAR(m2.abs_rel, ((0.1f / 1.0) + 0 + 0.5 + 1 + (1.24f - 1.0)) / 5, 1e-7);
  EXPECT_NEAR(m2.delta1, 3.0 / 5.0, 1e-12);
  EXPECT_EQ(DepthAccumulator().result().pixels, 0);
}

TEST(LabelMetrics, AccuracyAndMiou) {
  // gt 0 0 1 1 255(ignored), pred 0 1 1 1 0:
  // accuracy 3/4; class 0: inter 1, union 2 -> 1/2; class 1: inter 2, union 3 -> 2/3
  const uint8_t gt[5] = {0, 0, 1, 1, 255}, pred[5] = {0, 1, 1, 1, 0};
  LabelAccumulator acc(150);
  acc.add(pred, gt, 5);
  EXPECT_EQ(acc.pixels(), 4);
  EXPECT_DOUBLE_EQ(acc.accuracy(), 0.75);
  EXPECT_NEAR(acc.miou(), (0.5 + 2.0 / 3.0) / 2, 1e-12);
}
