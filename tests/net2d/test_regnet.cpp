// RegNetX-400MF against torchvision's own regnet_x_400mf (random BN statistics) and against the
// reference model's backbone_rgb stages.
#include <gtest/gtest.h>

#include "backbones/regnet.h"
#include "src/weights/weights_file.h"
#include "tests/net2d/net2d_test_util.h"

namespace mmism {
namespace {

void check_trunk(const std::string& weights, const std::string& input, const std::string& ref_prefix) {
  WeightsFile w = WeightsFile::open(test::golden(weights));
  RegNetX400MF net(w, "backbone_rgb.", 192, 256);
  RegNetX400MF::Work work;
  net.plan(work);
  std::vector<float> scratch(net.scratch_floats() + 1);
  std::array<Tensor, 5> c;
  std::array<CHW, 5> views;
  for (int l = 1; l <= 5; ++l) {
    c[l - 1].resize({1, net.channels(l), net.height(l), net.width(l)});
    views[l - 1] = as_chw(c[l - 1]);
  }
  const int expect_c[5] = {32, 32, 64, 160, 400}, expect_h[5] = {96, 48, 24, 12, 6};
  for (int l = 1; l <= 5; ++l) {
    EXPECT_EQ(net.channels(l), expect_c[l - 1]);
    EXPECT_EQ(net.height(l), expect_h[l - 1]);
  }
  Tensor x = test::load(input);
  for (int threads : {1, 2}) {
    for (auto& t : c) t.fill(NAN);
    net.run(as_chw(x), views, work, scratch.data(), threads);
    for (int l = 1; l <= 5; ++l)
      EXPECT_TRUE(test::close(test::load(ref_prefix + std::to_string(l) + ".npy"), c[l - 1],
                              "C" + std::to_string(l) + " threads " + std::to_string(threads)));
  }
}

TEST(RegNet, MatchesTorchvisionRegnetX400MF) {
  check_trunk("tv_regnet.safetensors", "tv/input.npy", "tv/c");
}

TEST(RegNet, MatchesReferenceBackbone) {
  check_trunk("net2d_f32.safetensors", "f32/frame1_rgb.npy", "f32/backbone_rgb.c");
}

TEST(RegNet, GflopIsRegnetX400MF) {
  WeightsFile w = WeightsFile::open(test::golden("tv_regnet.safetensors"));
  RegNetX400MF net(w, "backbone_rgb.", 192, 256);
  // docs/performance.md: 0.81 GFLOP at 192x256 (2 x MACs).
  EXPECT_NEAR(net.gflop(), 0.81, 0.02);
}

TEST(RegNet, MissingTensorIsNamed) {
  WeightsFile w = WeightsFile::open(test::golden("tv_regnet.safetensors"));
  try {
    RegNetX400MF net(w, "nothere.", 192, 256);
    FAIL() << "no exception";
  } catch (const WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find("nothere.stem.0.weight"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mmism
