// Each 2D module fed the reference's own inputs (so errors do not accumulate across modules),
// compared with the reference's outputs: docs/model.md §10 bounds.
#include <gtest/gtest.h>

#include <cstring>

#include "backbones/sparse_depth.h"
#include "heads/depth_head.h"
#include "heads/egomotion_head.h"
#include "heads/pose_decode.h"
#include "heads/pose_head.h"
#include "heads/seg_head.h"
#include "neck/bifpn.h"
#include "src/weights/weights_file.h"
#include "tests/net2d/net2d_test_util.h"

namespace mmism {
namespace {

class Modules : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { w_ = new WeightsFile(WeightsFile::open(test::golden("net2d_f32.safetensors"))); }
  static void TearDownTestSuite() { delete w_; }
  static Tensor ref(const std::string& name) { return test::load("f32/" + name + ".npy"); }
  static WeightsFile* w_;
};
WeightsFile* Modules::w_ = nullptr;

TEST_F(Modules, SparseDepthBackbone) {
  SparseDepthBackbone spd(*w_, "backbone_spd.", 48, 64);
  SparseDepthBackbone::Work work;
  spd.plan(work);
  std::vector<float> scratch(spd.scratch_floats() + 1);
  std::array<Tensor, 4> s;
  std::array<CHW, 4> v;
  for (int l = 2; l <= 5; ++l) {
    s[l - 2].resize({1, spd.channels(l), spd.height(l), spd.width(l)});
    v[l - 2] = as_chw(s[l - 2]);
  }
  Tensor x = ref("frame1_sparse");
  for (int threads : {1, 2}) {
    spd.run(as_chw(x), v, work, scratch.data(), threads);
    for (int l = 2; l <= 5; ++l)
      EXPECT_TRUE(test::close(ref("backbone_spd.s" + std::to_string(l)), s[l - 2], "S" + std::to_string(l)));
  }
}

TEST_F(Modules, BiFPN) {
  BiFPN neck(*w_, "neck.", {32, 64, 160, 400}, 48, 64);
  BiFPN::Work work;
  neck.plan(work);
  std::vector<float> scratch(neck.scratch_floats() + 1);
  std::array<Tensor, 4> c, p;
  std::array<ConstCHW, 4> in;
  std::array<CHW, 4> out;
  for (int l = 2; l <= 5; ++l) {
    c[l - 2] = ref("backbone_rgb.c" + std::to_string(l));
    in[l - 2] = as_chw(static_cast<const Tensor&>(c[l - 2]));
    p[l - 2].resize({1, 64, neck.height(l), neck.width(l)});
    out[l - 2] = as_chw(p[l - 2]);
  }
  for (int threads : {1, 2}) {
    neck.run(in, out, work, scratch.data(), threads);
    for (int l = 2; l <= 5; ++l)
      EXPECT_TRUE(test::close(ref("neck.p" + std::to_string(l)), p[l - 2], "P" + std::to_string(l)));
  }
}

TEST_F(Modules, DepthHead) {
  const std::array<int, 5> ec{32, 48, 96, 224, 528}, eh{96, 48, 24, 12, 6}, ew{128, 64, 32, 16, 8};
  DepthHead head(*w_, "head_depth.", ec, eh, ew, 0.1f, 10.f);
  DepthHead::Work work;
  head.plan(work);
  std::vector<float> scratch(head.scratch_floats() + 1);
  // E0 = C1, E_i = C_{i+1} ‖ S_{i+1} from the reference's features.
  std::array<Tensor, 5> e;
  std::array<ConstCHW, 5> views;
  for (int i = 0; i < 4; ++i) {
    Tensor c = ref("backbone_rgb.c" + std::to_string(i + 1));
    e[i] = test::zeros({1, ec[i], eh[i], ew[i]});
    std::memcpy(e[i].data(), c.data(), sizeof(float) * c.numel());
    if (i > 0) {
      Tensor s = ref("backbone_spd.s" + std::to_string(i + 1));
      std::memcpy(e[i].data() + c.numel(), s.data(), sizeof(float) * s.numel());
    }
  }
  e[4] = ref("ego.features");  // C5 ‖ S5
  for (int i = 0; i < 5; ++i) views[i] = as_chw(static_cast<const Tensor&>(e[i]));
  Tensor disp({1, 1, 192, 256}), depth({1, 1, 192, 256});
  for (int threads : {1, 2}) {
    head.run(views, work, as_chw(disp), as_chw(depth), scratch.data(), threads);
    EXPECT_TRUE(test::close(ref("head_depth.disp0"), disp, "disp0"));
    EXPECT_TRUE(test::close_relative(ref("head_depth.depth"), depth.data(), depth.numel(), "depth", 1e-3));
  }
}

TEST_F(Modules, SegHead) {
  SegHead head(*w_, "head_seg.", 48, 64, 192, 256, 150);
  ASSERT_EQ(head.num_classes(), 150);
  SegHead::Work work;
  head.plan(work);
  std::vector<float> scratch(head.scratch_floats() + 1);
  std::array<Tensor, 4> p;
  std::array<ConstCHW, 4> in;
  for (int l = 2; l <= 5; ++l) {
    p[l - 2] = ref("neck.p" + std::to_string(l));
    in[l - 2] = as_chw(static_cast<const Tensor&>(p[l - 2]));
  }
  Tensor logits({1, 150, 48, 64}), prob({1, 150, 48, 64});
  std::vector<uint8_t> labels(192 * 256);
  for (int threads : {1, 2}) {
    head.run(in, work, as_chw(logits), as_chw(prob), labels.data(), scratch.data(), threads);
    EXPECT_TRUE(test::close(ref("head_seg.logits"), logits, "logits"));
    EXPECT_TRUE(test::close(ref("head_seg.prob"), prob, "prob"));
    EXPECT_TRUE(test::labels_agree(ref("head_seg.labels"), labels.data(), int64_t(labels.size())));
  }
}

// Labels from the reference's own logits: only the fused upsample + argmax is under test, so
// the agreement should be exact but for float ties.
TEST_F(Modules, SegLabelsFromReferenceLogits) {
  SegHead head(*w_, "head_seg.", 48, 64, 192, 256, 150);
  SegHead::Work work;
  head.plan(work);
  Tensor logits = ref("head_seg.logits");
  std::vector<uint8_t> labels(192 * 256);
  for (int threads : {1, 2}) {
    head.labels_from_logits(as_chw(static_cast<const Tensor&>(logits)), work, labels.data(), threads);
    EXPECT_TRUE(test::labels_agree(ref("head_seg.labels"), labels.data(), int64_t(labels.size()), 0.9999));
  }
}

TEST_F(Modules, PoseHeadAndDecode) {
  PoseHead head(*w_, "head_pose.", 17, 48, 64);
  PoseHead::Work work;
  head.plan(work);
  std::vector<float> scratch(head.scratch_floats() + 1);
  Tensor p2 = ref("neck.p2");
  std::array<Tensor, PoseHead::kHeads> maps;
  std::array<CHW, PoseHead::kHeads> views;
  for (int i = 0; i < PoseHead::kHeads; ++i) {
    maps[i].resize({1, head.out_channels(i), 48, 64});
    views[i] = as_chw(maps[i]);
  }
  PoseDecoder dec(48, 64, PoseDecodeParams{});
  PoseDecoder::Work dwork;
  dec.plan(dwork);
  std::vector<PoseDetection> dets(dec.k());
  Tensor det({dec.k(), 40}), js({dec.k(), 17});
  for (int threads : {1, 2}) {
    head.run(as_chw(static_cast<const Tensor&>(p2)), views, work, scratch.data(), threads);
    for (int i = 0; i < PoseHead::kHeads; ++i)
      EXPECT_TRUE(test::close(ref(std::string("head_pose.") + PoseHead::head_name(i)), maps[i],
                              PoseHead::head_name(i)));
    PoseHeadMaps hm{views[0], views[1], views[2], views[3], views[4], views[5]};
    dec.decode(hm, dwork, dets.data(), det.data(), js.data());
    EXPECT_TRUE(test::poses_match(ref("head_pose.detections"), det.data(), ref("head_pose.joint_scores"),
                                  js.data(), dec.k(), 17, 4.f));
  }
}

TEST_F(Modules, EgoMotionHead) {
  EgoMotionHead head(*w_, "head_egomotion.", 528, 6, 8);
  EgoMotionHead::Work work;
  head.plan(work);
  std::vector<float> scratch(head.scratch_floats() + 1);
  Tensor f0 = ref("frame0_ego.features"), f1 = ref("ego.features");
  Tensor pose({1, 6});
  for (int threads : {1, 2}) {
    EgoMotionHead::reset(work);
    EXPECT_FALSE(head.run(as_chw(static_cast<const Tensor&>(f0)), work, pose.data(), scratch.data(), threads));
    ASSERT_TRUE(head.run(as_chw(static_cast<const Tensor&>(f1)), work, pose.data(), scratch.data(), threads));
    EXPECT_TRUE(test::close(ref("head_egomotion.pose"), pose, "ego pose"));
  }
}

}  // namespace
}  // namespace mmism
