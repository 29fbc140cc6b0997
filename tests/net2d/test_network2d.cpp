// Network2D end to end against the reference model (docs/model.md §10): every stage by its
// dump name, fp16 weights, task subsets, sub-graph selection, bad inputs and missing tensors.
#include <gtest/gtest.h>

#include "src/model/network2d.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"
#include "tests/net2d/net2d_test_util.h"

namespace mmism {
namespace {

struct Loaded {
  WeightsFile w;
  Config cfg;
  explicit Loaded(const std::string& file)
      : w(WeightsFile::open(test::golden(file))), cfg(parse_config(w.config_json(), w.source())) {}
};

const char* kStages[] = {
    "backbone_rgb.c1", "backbone_rgb.c2", "backbone_rgb.c3", "backbone_rgb.c4", "backbone_rgb.c5",
    "backbone_spd.s2", "backbone_spd.s3", "backbone_spd.s4", "backbone_spd.s5", "ego.features",
    "neck.p2", "neck.p3", "neck.p4", "neck.p5", "head_depth.disp0", "head_seg.logits", "head_seg.prob",
    "head_pose.hm", "head_pose.wh", "head_pose.reg", "head_pose.hps", "head_pose.hm_hp",
    "head_pose.hp_offset", "head_egomotion.pose"};

Net2DRequest all_tasks() {
  Net2DRequest r;
  r.depth = r.seg = r.pose = r.ego = true;
  return r;
}

// Runs frame 0 (ego only, to seed the previous frame) and frame 1 (all tasks), then compares
// every stage with the reference outputs in `dir`. `rel` is the §10 stage bound.
void end_to_end(const std::string& file, const std::string& dir, int threads, double rel) {
  Loaded m(file);
  Network2D net(m.w, m.cfg);
  auto state = net.make_state();
  Tensor rgb0 = test::load(dir + "/frame0_rgb.npy"), sp0 = test::load(dir + "/frame0_sparse.npy");
  Tensor rgb1 = test::load(dir + "/frame1_rgb.npy"), sp1 = test::load(dir + "/frame1_sparse.npy");
  Net2DRequest ego;
  ego.ego = true;
  for (int rep = 0; rep < 2; ++rep) {  // the second pass reuses the planned state
    Network2D::reset_sequence(*state);
    std::vector<StageTime> times;
    net.run(as_chw(rgb0), as_chw(sp0), ego, *state, threads, &times);
    std::array<double, 6> motion{};
    EXPECT_FALSE(Network2D::ego(*state, motion));
    times.clear();
    net.run(as_chw(rgb1), as_chw(sp1), all_tasks(), *state, threads, &times);
    for (const char* name : kStages) {
      const Tensor* t = Network2D::stage(*state, name);
      ASSERT_NE(t, nullptr) << name;
      Tensor ref = test::load(dir + "/" + name + ".npy");
      EXPECT_EQ(shape_str(t->shape()), shape_str(ref.shape())) << name;
      EXPECT_TRUE(test::close(ref, *t, name, rel));
    }
    const Tensor* depth = Network2D::depth(*state);
    ASSERT_NE(depth, nullptr);
    EXPECT_TRUE(test::close_relative(test::load(dir + "/head_depth.depth.npy"), depth->data(),
                                     depth->numel(), "depth", 1e-3));
    const auto* labels = Network2D::labels(*state);
    ASSERT_NE(labels, nullptr);
    EXPECT_TRUE(test::labels_agree(test::load(dir + "/head_seg.labels.npy"), labels->data(),
                                   int64_t(labels->size())));
    const Tensor* lab = Network2D::stage(*state, "head_seg.labels");
    ASSERT_NE(lab, nullptr);
    EXPECT_EQ(shape_str(lab->shape()), "[1, 192, 256]");
    const Tensor* det = Network2D::stage(*state, "head_pose.detections");
    const Tensor* js = Network2D::stage(*state, "head_pose.joint_scores");
    ASSERT_TRUE(det && js);
    EXPECT_TRUE(test::poses_match(test::load(dir + "/head_pose.detections.npy"), det->data(),
                                  test::load(dir + "/head_pose.joint_scores.npy"), js->data(), 100,
                                  17, 4.f));
    const auto* poses = Network2D::poses(*state);
    ASSERT_TRUE(poses && poses->size() == 100u);
    EXPECT_EQ((*poses)[3].kps[5], (*det)[3 * 40 + 10]);
    ASSERT_TRUE(Network2D::ego(*state, motion));
    Tensor ref_ego = test::load(dir + "/head_egomotion.pose.npy");
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(motion[i], ref_ego[i], rel * 1.0);
    // Per-stage timings with GFLOP.
    bool saw_rgb = false;
    for (const StageTime& s : times) {
      EXPECT_GE(s.ms, 0.0);
      if (s.name == "backbone_rgb") {
        saw_rgb = true;
        EXPECT_NEAR(s.gflop, 0.81, 0.02);
      }
    }
    EXPECT_TRUE(saw_rgb);
    EXPECT_GE(times.size(), 7u);
  }
}

TEST(Network2D, EndToEndF32OneThread) { end_to_end("net2d_f32.safetensors", "f32", 1, 1e-4); }
TEST(Network2D, EndToEndF32TwoThreads) { end_to_end("net2d_f32.safetensors", "f32", 2, 1e-4); }

// fp16 weights: the reference ran with the same fp16-rounded weights (export.py --fp16 rounds
// the model before writing, and make_golden.py reads the file back), so both sides compute with
// identical weight values and differ only by float32 arithmetic order, as in the f32 case. The
// bound therefore stays the §10 stage bound, 1e-4 * max(1, max|ref|); rounding the weights to
// fp16 is not part of the error budget (it would be ~1e-3 relative against the f32 reference).
TEST(Network2D, EndToEndF16Weights) {
  Loaded m("net2d_f16.safetensors");
  EXPECT_EQ(m.w.entry("backbone_rgb.stem.0.weight").dtype, DType::F16);
  end_to_end("net2d_f16.safetensors", "f16", 2, 1e-4);
}

TEST(Network2D, DepthOnlyFile) {
  Loaded m("depth_only.safetensors");
  Network2D net(m.w, m.cfg);
  std::string missing;
  Net2DRequest depth;
  depth.depth = true;
  EXPECT_TRUE(net.supports(depth, &missing));
  Net2DRequest seg;
  seg.seg = true;
  EXPECT_FALSE(net.supports(seg, &missing));
  EXPECT_EQ(missing, "seg");
  auto state = net.make_state();
  Tensor rgb = test::load("depth_only/frame1_rgb.npy"), sp = test::load("depth_only/frame1_sparse.npy");
  net.run(as_chw(rgb), as_chw(sp), depth, *state, 2, nullptr);
  ASSERT_NE(Network2D::depth(*state), nullptr);
  EXPECT_TRUE(test::close_relative(test::load("depth_only/head_depth.depth.npy"),
                                   Network2D::depth(*state)->data(), 192 * 256, "depth", 1e-3));
  EXPECT_EQ(Network2D::stage(*state, "neck.p2"), nullptr);  // no neck in the file
  try {
    net.run(as_chw(rgb), as_chw(sp), seg, *state, 1, nullptr);
    FAIL() << "seg on a depth-only file did not throw";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("seg"), std::string::npos) << msg;
    EXPECT_NE(msg.find("depth_only.safetensors"), std::string::npos) << msg;
  }
}

TEST(Network2D, RunsOnlyTheNeededSubgraph) {
  Loaded m("net2d_f32.safetensors");
  Network2D net(m.w, m.cfg);
  auto state = net.make_state();
  Tensor rgb = test::load("f32/frame1_rgb.npy"), sp = test::load("f32/frame1_sparse.npy");
  Net2DRequest pose;
  pose.pose = true;
  std::vector<StageTime> times;
  net.run(as_chw(rgb), ConstCHW(), pose, *state, 1, &times);  // pose needs no sparse input
  EXPECT_NE(Network2D::poses(*state), nullptr);
  EXPECT_EQ(Network2D::stage(*state, "backbone_spd.s2"), nullptr);
  EXPECT_EQ(Network2D::depth(*state), nullptr);
  EXPECT_EQ(Network2D::labels(*state), nullptr);
  for (const StageTime& s : times) EXPECT_TRUE(s.name != "backbone_spd" && s.name != "head_depth") << s.name;
  EXPECT_TRUE(test::close(test::load("f32/head_pose.hm.npy"), *Network2D::stage(*state, "head_pose.hm"), "hm"));

  Net2DRequest depth;
  depth.depth = true;
  times.clear();
  net.run(as_chw(rgb), as_chw(sp), depth, *state, 1, &times);
  EXPECT_EQ(Network2D::stage(*state, "neck.p2"), nullptr);
  EXPECT_EQ(Network2D::poses(*state), nullptr);
  for (const StageTime& s : times) EXPECT_TRUE(s.name != "neck" && s.name != "head_pose") << s.name;
  EXPECT_TRUE(test::close_relative(test::load("f32/head_depth.depth.npy"), Network2D::depth(*state)->data(),
                                   192 * 256, "depth", 1e-3));
}

TEST(Network2D, EgoNeedsAPreviousFrame) {
  Loaded m("net2d_f32.safetensors");
  Network2D net(m.w, m.cfg);
  auto state = net.make_state();
  Tensor rgb = test::load("f32/frame1_rgb.npy"), sp = test::load("f32/frame1_sparse.npy");
  Net2DRequest ego;
  ego.ego = true;
  std::array<double, 6> motion{};
  net.run(as_chw(rgb), as_chw(sp), ego, *state, 1, nullptr);
  EXPECT_FALSE(Network2D::ego(*state, motion));
  net.run(as_chw(rgb), as_chw(sp), ego, *state, 1, nullptr);
  EXPECT_TRUE(Network2D::ego(*state, motion));
  Network2D::reset_sequence(*state);
  net.run(as_chw(rgb), as_chw(sp), ego, *state, 1, nullptr);
  EXPECT_FALSE(Network2D::ego(*state, motion));
}

TEST(Network2D, BadInputSizesThrowClearErrors) {
  Loaded m("net2d_f32.safetensors");
  Network2D net(m.w, m.cfg);
  auto state = net.make_state();
  Tensor rgb = test::load("f32/frame1_rgb.npy"), sp = test::load("f32/frame1_sparse.npy");
  Tensor bad_rgb({1, 3, 100, 120}), bad_sp({1, 2, 24, 32}), one_ch({1, 1, 192, 256});
  bad_rgb.fill(0.f);
  bad_sp.fill(0.f);
  one_ch.fill(0.f);
  auto expect_error = [&](ConstCHW r, ConstCHW s, const std::string& needle) {
    try {
      net.run(r, s, all_tasks(), *state, 1, nullptr);
      ADD_FAILURE() << "no exception for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(as_chw(bad_rgb), as_chw(sp), "rgb input must be 3x192x256, got 3x100x120");
  expect_error(as_chw(one_ch), as_chw(sp), "rgb input must be 3x192x256, got 1x192x256");
  expect_error(as_chw(rgb), as_chw(bad_sp), "sparse input must be 2x48x64, got 2x24x32");
  expect_error(as_chw(rgb), ConstCHW(), "sparse input must be 2x48x64");
}

TEST(Network2D, MissingTensorNamesIt) {
  Loaded m("missing_tensor.safetensors");
  try {
    Network2D net(m.w, m.cfg);
    FAIL() << "no exception";
  } catch (const WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find("head_depth.upconv2_1.conv.weight"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mmism
