// The 3D branch against the PyTorch reference (tools/mmism_ref/det3d.py) with random weights:
// goldens from tests/net3d/make_goldens.py. Given the same input points: FPS / ball-query /
// three-NN indices identical, every stage within 1e-4 * max(1, max|ref|), boxes matched one to
// one (IoU >= 0.99, score +-1e-4). From depth: det.points within tolerance, same boxes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "heads/box_nms.h"
#include "src/geometry/oriented_box.h"
#include "src/kernels/ball_query.h"
#include "src/kernels/fps.h"
#include "src/kernels/fps_grid.h"
#include "src/kernels/three_nn.h"
#include "src/model/detector3d.h"
#include "src/runtime/npy.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace {

std::string dir(const std::string& c) { return std::string(MMISM_GOLDEN_DIR) + "/net3d_golden/" + c + "/"; }
bool exists(const std::string& p) { return std::ifstream(p).good(); }

struct Case {
  std::string name;
  WeightsFile weights;
  Config cfg;
  NpyArray depth, rgb, K, pose, has_pose, seg;
  bool has_seg = false;
  std::unique_ptr<Detector3D> det;
  std::unique_ptr<Detector3DState> state;

  explicit Case(const std::string& n)
      : name(n), weights(WeightsFile::open(dir(n) + "weights.safetensors")),
        cfg(parse_config(weights.config_json(), dir(n) + "weights.safetensors")) {
    depth = read_npy(dir(n) + "in.depth.npy");
    rgb = read_npy(dir(n) + "in.rgb.npy");
    K = read_npy(dir(n) + "in.K.npy");
    pose = read_npy(dir(n) + "in.pose.npy");
    has_pose = read_npy(dir(n) + "in.has_pose.npy");
    has_seg = exists(dir(n) + "in.seg_prob.npy");
    if (has_seg) seg = read_npy(dir(n) + "in.seg_prob.npy");
    det = std::make_unique<Detector3D>(weights, cfg);
    state = det->make_state(2);
  }

  std::vector<float> depth_f, K_f, seg_f;
  Det3DInput input(const float* points = nullptr, int n = 0) {
    depth_f = depth.to_float();
    K_f = K.to_float();
    const std::vector<double> pd = pose_as_double();
    Det3DInput in;
    in.depth = ConstCHW(depth_f.data(), 1, int(depth.shape[0]), int(depth.shape[1]));
    in.rgb = reinterpret_cast<const uint8_t*>(rgb.bytes.data());
    in.fx = K_f[0], in.fy = K_f[1], in.cx = K_f[2], in.cy = K_f[3];
    in.has_pose = has_pose.to_int()[0] != 0;
    for (int i = 0; i < 16; ++i) in.pose[i] = pd[i];
    if (has_seg) {
      seg_f = seg.to_float();
      in.seg_prob = ConstCHW(seg_f.data(), int(seg.shape[1]), int(seg.shape[2]), int(seg.shape[3]));
    }
    in.points = points;
    in.num_points = n;
    return in;
  }
  std::vector<double> pose_as_double() const {
    if (pose.dtype != "<f8" || pose.numel() != 16) throw std::runtime_error("in.pose.npy: expected 4x4 float64");
    std::vector<double> d(16);
    std::memcpy(d.data(), pose.bytes.data(), 16 * sizeof(double));
    return d;
  }
};

// max|ref - ours| <= 1e-4 * max(1, max|ref|), shapes equal.
void expect_close(const std::string& what, const NpyArray& ref, const Tensor* got, double tol = 1e-4) {
  ASSERT_NE(got, nullptr) << what << " not computed";
  ASSERT_EQ(shape_numel(ref.shape), got->numel()) << what << ": shape " << shape_str(ref.shape) << " vs "
                                                  << shape_str(got->shape());
  EXPECT_EQ(ref.shape, got->shape()) << what;
  const auto r = ref.to_float();
  double maxref = 1, maxerr = 0;
  int64_t worst = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    maxref = std::max(maxref, double(std::abs(r[i])));
    const double e = std::abs(double(r[i]) - (*got)[i]);
    if (!(e <= maxerr)) maxerr = e, worst = int64_t(i);
  }
  EXPECT_LE(maxerr, tol * maxref) << what << ": max error " << maxerr << " at " << worst << " (ref "
                                  << r[worst] << ", ours " << (*got)[worst] << "), max|ref| " << maxref;
}

void expect_equal_ints(const std::string& what, const NpyArray& ref, const Tensor* got) {
  ASSERT_NE(got, nullptr) << what;
  const auto r = ref.to_int();
  ASSERT_EQ(int64_t(r.size()), got->numel()) << what;
  int64_t bad = 0, first = -1;
  for (size_t i = 0; i < r.size(); ++i)
    if (r[i] != int64_t((*got)[i])) ++bad, first = first < 0 ? int64_t(i) : first;
  EXPECT_EQ(bad, 0) << what << ": " << bad << " indices differ, first at " << first;
}

// One-to-one match of K x 9 box rows (centre, size, heading, class, score).
void expect_boxes_match(const std::string& what, const NpyArray& ref, const Tensor* got) {
  ASSERT_NE(got, nullptr);
  const auto r = ref.to_float();
  const int nr = int(ref.shape[0]), ng = int(got->dim(0));
  EXPECT_EQ(nr, ng) << what << ": box count";
  std::vector<char> used(ng, 0);
  int matched = 0;
  auto box = [](const float* b) {
    OrientedBox o;
    for (int k = 0; k < 3; ++k) o.center[k] = b[k], o.size[k] = b[3 + k];
    o.heading = b[6];
    return o;
  };
  for (int i = 0; i < nr; ++i) {
    const float* a = &r[size_t(i) * 9];
    double lo_a[3], hi_a[3];
    box_corner_bounds(box(a), lo_a, hi_a);
    int best = -1;
    double best_iou = 0;
    for (int j = 0; j < ng; ++j) {
      const float* b = got->data() + j * 9;
      if (used[j] || b[7] != a[7] || std::abs(b[8] - a[8]) > 1e-4) continue;
      double lo_b[3], hi_b[3];
      box_corner_bounds(box(b), lo_b, hi_b);
      const double iou = aabb_iou(lo_a, hi_a, lo_b, hi_b);
      if (iou > best_iou) best_iou = iou, best = j;
    }
    if (best >= 0 && best_iou >= 0.99) {
      used[best] = 1;
      ++matched;
    } else {
      ADD_FAILURE() << what << ": reference box " << i << " (class " << a[7] << ", score " << a[8]
                    << ") unmatched, best IoU " << best_iou;
    }
  }
  for (int j = 0; j < ng; ++j)
    if (!used[j]) ADD_FAILURE() << what << ": our box " << j << " (class " << (*got)[j * 9 + 7] << ", score "
                                << (*got)[j * 9 + 8] << ") unmatched";
  EXPECT_EQ(matched, nr);
}

const char* kStages[] = {"backbone_pc.sa1_xyz", "backbone_pc.sa2_xyz", "backbone_pc.sa3_xyz",
                         "backbone_pc.sa4_xyz", "backbone_pc.sa1_features", "backbone_pc.sa2_features",
                         "backbone_pc.sa3_features", "backbone_pc.sa4_features",
                         "backbone_pc.fp2_features", "fusion.features", "vgen.vote_xyz",
                         "vgen.vote_features", "pnet.scores", "pnet.aggregated_xyz",
                         "det.proposal_boxes"};
const char* kIndexStages[] = {"backbone_pc.sa1_inds", "backbone_pc.sa2_inds", "backbone_pc.sa3_inds",
                              "backbone_pc.sa4_inds", "pnet.aggregated_inds"};

void check_stages(Case& c, const std::string& tag) {
  for (const char* s : kIndexStages) expect_equal_ints(tag + s, read_npy(dir(c.name) + s + ".npy"),
                                                       Detector3D::stage(*c.state, s));
  for (const char* s : kStages) {
    const std::string p = dir(c.name) + s + ".npy";
    if (!exists(p)) {
      EXPECT_EQ(Detector3D::stage(*c.state, s), nullptr) << s;
      continue;
    }
    expect_close(tag + s, read_npy(p), Detector3D::stage(*c.state, s));
  }
  // Counts: ours stop at det_min_points_in_box and skip boxes below the objectness threshold.
  const auto rc = read_npy(dir(c.name) + "det.proposal_counts.npy").to_int();
  const Tensor* pc = Detector3D::stage(*c.state, "det.proposal_counts");
  const Tensor* pb = Detector3D::stage(*c.state, "det.proposal_boxes");
  ASSERT_TRUE(pc && pb);
  for (size_t i = 0; i < rc.size(); ++i)
    if ((*pb)[i * 9 + 8] > c.cfg.det_objectness_threshold) {
      EXPECT_EQ(int64_t((*pc)[i]), std::min<int64_t>(rc[i], c.cfg.det_min_points_in_box)) << "proposal " << i;
    }
  expect_boxes_match(tag + "det.boxes", read_npy(dir(c.name) + "det.boxes.npy"), Detector3D::stage(*c.state, "det.boxes"));
  // World boxes (centroid 3, axes 9, lengths 3) in kept order.
  const auto wb = read_npy(dir(c.name) + "det.world_boxes.npy");
  const auto w = wb.to_float();
  const auto& boxes = Detector3D::boxes(*c.state);
  ASSERT_EQ(int64_t(boxes.size()), wb.shape[0]);
  for (size_t i = 0; i < boxes.size(); ++i) {
    const float* r = &w[i * 15];
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(boxes[i].centroid[k], r[k], 1e-4 * std::max(1.f, std::abs(r[k])));
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(boxes[i].axes[k], r[3 + k], 1e-4);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(boxes[i].lengths[k], r[12 + k], 1e-4);
  }
}

class Golden : public ::testing::TestWithParam<std::string> {};

TEST_P(Golden, FromReferencePoints) {
  Case c(GetParam());
  const NpyArray pts = read_npy(dir(c.name) + "det.points.npy");
  const auto p = pts.to_float();
  for (int threads : {1, 2}) {
    c.det->run(c.input(p.data(), int(pts.shape[0])), *c.state, threads, nullptr);
    check_stages(c, c.name + " points, " + std::to_string(threads) + " threads: ");
  }
}

TEST_P(Golden, FromDepth) {
  Case c(GetParam());
  std::vector<StageTime> t;
  c.det->run(c.input(), *c.state, 2, &t);
  const NpyArray ref = read_npy(dir(c.name) + "det.points.npy");
  const Tensor* got = Detector3D::stage(*c.state, "det.points");
  expect_close(c.name + " det.points", ref, got);
  // Float64 geometry in the reference's order: the points should be bit-identical, so every
  // later stage (and its indices) is then the points test again.
  const auto r = ref.to_float();
  int64_t diff = 0;
  for (size_t i = 0; i < r.size() && got && int64_t(i) < got->numel(); ++i) diff += r[i] != (*got)[i];
  EXPECT_EQ(diff, 0) << "det.points values not bit-identical";
  check_stages(c, c.name + " depth: ");
  EXPECT_FALSE(t.empty());
}

TEST_P(Golden, PointOpsOnReferenceSets) {
  Case c(GetParam());
  const char* src[5] = {"det.points", "backbone_pc.sa1_xyz", "backbone_pc.sa2_xyz", "backbone_pc.sa3_xyz", "vgen.vote_xyz"};
  const char* ctr[5] = {"backbone_pc.sa1_xyz", "backbone_pc.sa2_xyz", "backbone_pc.sa3_xyz", "backbone_pc.sa4_xyz", "pnet.aggregated_xyz"};
  const char* inds[5] = {"backbone_pc.sa1_inds", "backbone_pc.sa2_inds", "backbone_pc.sa3_inds", "backbone_pc.sa4_inds", "pnet.aggregated_inds"};
  const float radius[5] = {0.2f, 0.4f, 0.8f, 1.2f, 0.3f};
  const int ns[5] = {64, 32, 16, 16, 16};
  for (int k = 0; k < 5; ++k) {
    const NpyArray a = read_npy(dir(c.name) + src[k] + ".npy");
    const auto xyz = a.to_float();
    const int n = int(a.shape[0]), stride = int(a.shape[1]);
    const auto ref_inds = read_npy(dir(c.name) + inds[k] + ".npy").to_int();
    const int np = int(ref_inds.size());
    std::vector<float> scratch(fps_scratch_floats(n, 2));
    std::vector<int32_t> got(np);
    for (int threads : {1, 2}) {
      furthest_point_sample(xyz.data(), stride, n, np, got.data(), scratch.data(), threads);
      EXPECT_EQ(std::vector<int64_t>(got.begin(), got.end()), ref_inds) << "FPS " << src[k] << " threads " << threads;
    }
    FpsGrid fg;
    fg.reserve(n);
    fg.run(xyz.data(), stride, n, np, got.data());
    EXPECT_EQ(std::vector<int64_t>(got.begin(), got.end()), ref_inds) << "FPS grid " << src[k];
    const auto centres = read_npy(dir(c.name) + ctr[k] + ".npy").to_float();
    const auto ref_ball = read_npy(dir(c.name) + "ref.ball" + std::to_string(k + 1) + ".npy").to_int();
    BallQueryGrid grid;
    grid.reserve(n, ns[k], 2);
    grid.build(xyz.data(), stride, n, radius[k]);
    std::vector<int32_t> ball(size_t(np) * ns[k]);
    grid.query(centres.data(), 3, np, ns[k], ball.data(), 2);
    EXPECT_EQ(std::vector<int64_t>(ball.begin(), ball.end()), ref_ball) << "ball query " << src[k];
  }
  const char* unk[2] = {"backbone_pc.sa3_xyz", "backbone_pc.sa2_xyz"};
  const char* kn[2] = {"backbone_pc.sa4_xyz", "backbone_pc.sa3_xyz"};
  for (int k = 0; k < 2; ++k) {
    const auto u = read_npy(dir(c.name) + unk[k] + ".npy").to_float();
    const auto q = read_npy(dir(c.name) + kn[k] + ".npy").to_float();
    const int n = int(u.size() / 3), m = int(q.size() / 3);
    std::vector<int32_t> idx(size_t(n) * 3);
    std::vector<float> dist(size_t(n) * 3), scratch(three_nn_scratch_floats(m));
    three_nn(u.data(), 3, n, q.data(), 3, m, idx.data(), dist.data(), scratch.data(), 2);
    const std::string base = dir(c.name) + "ref.three_nn" + std::to_string(k + 1);
    EXPECT_EQ(std::vector<int64_t>(idx.begin(), idx.end()), read_npy(base + "_idx.npy").to_int()) << "three_nn " << k;
    EXPECT_EQ(dist, read_npy(base + "_dist.npy").to_float()) << "three_nn dist " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Net3d, Golden, ::testing::Values("room", "sparse", "plain"));

TEST(Crafted, NoValidPixelsGivesNoBoxes) {
  Case c("room");
  std::vector<float> d(192 * 256, 0.f);
  for (int i = 0; i < 192 * 256; i += 3) d[i] = NAN;
  for (int i = 1; i < 192 * 256; i += 3) d[i] = INFINITY;
  Det3DInput in = c.input();
  in.depth = ConstCHW(d.data(), 1, 192, 256);
  c.det->run(in, *c.state, 2, nullptr);
  EXPECT_TRUE(Detector3D::boxes(*c.state).empty());
  ASSERT_NE(Detector3D::stage(*c.state, "det.points"), nullptr);
  EXPECT_EQ(Detector3D::stage(*c.state, "det.points")->dim(0), 0);
  EXPECT_EQ(Detector3D::stage(*c.state, "det.boxes")->dim(0), 0);
  EXPECT_EQ(Detector3D::stage(*c.state, "backbone_pc.sa1_xyz"), nullptr);
  // And the state is still good for a normal frame afterwards.
  c.det->run(c.input(), *c.state, 2, nullptr);
  EXPECT_EQ(Detector3D::stage(*c.state, "det.points")->dim(0), c.cfg.num_points);
}

TEST(Crafted, NonFiniteDepthIsMaskedNeverPropagated) {
  Case c("room");
  std::vector<float> d = c.depth.to_float();
  for (size_t i = 0; i < d.size(); i += 7) d[i] = (i % 2) ? NAN : -INFINITY;
  Det3DInput in = c.input();
  in.depth = ConstCHW(d.data(), 1, 192, 256);
  c.det->run(in, *c.state, 2, nullptr);
  for (const char* s : {"det.points", "backbone_pc.fp2_features", "pnet.scores", "det.boxes"}) {
    const Tensor* t = Detector3D::stage(*c.state, s);
    ASSERT_NE(t, nullptr) << s;
    for (int64_t i = 0; i < t->numel(); ++i) ASSERT_TRUE(std::isfinite((*t)[i])) << s << " " << i;
  }
}

TEST(Crafted, BadInputsAreErrors) {
  Case c("room");
  Det3DInput in = c.input();
  std::vector<float> pts(7 * 100, 0.5f);
  pts[13] = NAN;
  Det3DInput bad = in;
  bad.points = pts.data();
  bad.num_points = 100;
  EXPECT_THROW(c.det->run(bad, *c.state, 1, nullptr), Error);
  bad = in;
  bad.seg_prob = ConstCHW();
  EXPECT_THROW(c.det->run(bad, *c.state, 1, nullptr), Error);
  bad = in;
  bad.pose[3] = INFINITY;
  EXPECT_THROW(c.det->run(bad, *c.state, 1, nullptr), Error);
  bad = in;
  bad.fx = 0;
  EXPECT_THROW(c.det->run(bad, *c.state, 1, nullptr), Error);
  // Few points, duplicates and points at the origin still run (FPS repeats / skips them).
  for (int i = 0; i < 100; ++i) pts[i * 7 + 0] = float(i % 4), pts[i * 7 + 1] = pts[i * 7 + 2] = 0.f;
  pts[13] = 0.f;
  bad = in;
  bad.points = pts.data();
  bad.num_points = 100;
  c.det->run(bad, *c.state, 2, nullptr);
  const Tensor* inds = Detector3D::stage(*c.state, "backbone_pc.sa1_inds");
  ASSERT_NE(inds, nullptr);
  for (int64_t j = 1; j < inds->numel(); ++j) {
    const int i = int((*inds)[j]);
    EXPECT_FALSE(i % 4 == 0 && i != 0) << "origin point " << i << " selected at " << j;
  }
}

}  // namespace
}  // namespace mmism
