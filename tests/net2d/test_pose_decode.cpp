// CenterNet multi_pose_decode on crafted raw head maps (peaks at borders, plateaus and ties
// around the top-K cut-off, joints outside boxes / below threshold / beyond the snapping radius,
// and a random case) against the reference decode tools/mmism_ref/pose_decode.py.
#include <gtest/gtest.h>

#include "heads/pose_decode.h"
#include "tests/net2d/net2d_test_util.h"

namespace mmism {
namespace {

class PoseDecode : public ::testing::TestWithParam<std::string> {};

TEST_P(PoseDecode, MatchesReference) {
  const std::string dir = "decode/" + GetParam() + "/";
  auto map = [&](const char* n) { return test::load(dir + n + ".npy"); };
  Tensor hm = map("hm"), wh = map("wh"), reg = map("reg"), hps = map("hps"), hm_hp = map("hm_hp"),
         off = map("hp_offset");
  auto v = [](const Tensor& t) { return as_chw(t); };
  PoseHeadMaps maps{v(hm), v(wh), v(reg), v(hps), v(hm_hp), v(off)};
  PoseDecoder dec(48, 64, PoseDecodeParams{});
  ASSERT_EQ(dec.k(), 100);
  PoseDecoder::Work work;
  dec.plan(work);
  std::vector<PoseDetection> out(dec.k());
  Tensor det({100, 40}), js({100, 17});
  dec.decode(maps, work, out.data(), det.data(), js.data());
  Tensor rdet = map("detections"), rjs = map("joint_scores");
  // The inputs are the reference's own, so one-to-one matching is required with tight bounds.
  EXPECT_TRUE(test::poses_match(rdet, det.data(), rjs, js.data(), 100, 17, 4.f, 1e-5, 1e-6));
  // And the order too: top-K ties resolve to the lower index exactly as the reference.
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(det[k * 40 + i], rdet[k * 40 + i], 1e-4) << "detection " << k << " box " << i;
    EXPECT_NEAR(det[k * 40 + 4], rdet[k * 40 + 4], 1e-6) << "detection " << k << " score";
    EXPECT_EQ(det[k * 40 + 39], 0.f);
  }
  // PoseDetection mirrors the 40 columns.
  EXPECT_EQ(out[0].x1, det[0]);
  EXPECT_EQ(out[0].score, det[4]);
  EXPECT_EQ(out[0].kps[33], det[38]);
  EXPECT_EQ(out[0].kp_scores[16], js[16]);
}

INSTANTIATE_TEST_SUITE_P(Crafted, PoseDecode, ::testing::Values("border", "ties", "joints", "random"));

TEST(PoseDecodeCases, CraftedCasesExerciseEveryRule) {
  // Guards the crafted data itself: snapped and regressed joints both occur in "joints".
  Tensor js = test::load("decode/joints/joint_scores.npy");
  int snapped = 0;
  for (int i = 0; i < 5 * 17; ++i) snapped += js[i] > 0;
  EXPECT_GT(snapped, 5);
  EXPECT_LT(snapped, 5 * 17);
}

TEST(PoseDecodeCases, WrongMapSizeThrows) {
  Tensor small({1, 1, 10, 10});
  small.fill(0.f);
  PoseDecoder dec(48, 64, PoseDecodeParams{});
  PoseDecoder::Work work;
  dec.plan(work);
  std::vector<PoseDetection> out(dec.k());
  ConstCHW s = as_chw(static_cast<const Tensor&>(small));
  EXPECT_THROW(dec.decode({s, s, s, s, s, s}, work, out.data(), nullptr, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace mmism
