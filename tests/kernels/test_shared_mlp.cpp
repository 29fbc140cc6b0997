// SharedMlp (fused column-tiled Conv1d + BN + ReLU chain) against torch Conv1d / BatchNorm1d /
// ReLU goldens, with and without the trailing max over column groups.
#include <gtest/gtest.h>

#include "golden_util.h"
#include "kernels/shared_mlp.h"

namespace mmism {
namespace {
using namespace kernel_test;

BatchNormParams bn_from(const std::vector<float>& rows, int c) {
  BatchNormParams bn;
  bn.gamma.assign(rows.begin(), rows.begin() + c);
  bn.beta.assign(rows.begin() + c, rows.begin() + 2 * c);
  bn.mean.assign(rows.begin() + 2 * c, rows.begin() + 3 * c);
  bn.var.assign(rows.begin() + 3 * c, rows.begin() + 4 * c);
  return bn;
}

SharedMlp make_mlp(std::vector<BatchNormParams>& bns) {
  const int widths[] = {7, 64, 64, 128};
  std::vector<SharedMlp::Layer> layers(3);
  bns.resize(3);
  for (int i = 0; i < 3; ++i) {
    layers[i].in_c = widths[i];
    layers[i].out_c = widths[i + 1];
    layers[i].weight = golden_vec("mlp_w" + std::to_string(i));
    bns[i] = bn_from(golden_vec("mlp_bn" + std::to_string(i)), widths[i + 1]);
    layers[i].bn = &bns[i];
    layers[i].act = Act::ReLU;
  }
  return SharedMlp(layers);
}

TEST(KernelsSharedMlp, MatchesTorchChain) {
  std::vector<BatchNormParams> bns;
  const SharedMlp mlp = make_mlp(bns);
  const Tensor in = golden("mlp_in"), ref = golden("mlp_out");
  const int n = int(in.dim(-1));
  ASSERT_TRUE(nontrivial(ref));
  for (int threads : {1, 2}) {
    std::vector<float> scratch(mlp.scratch_floats(threads), std::numeric_limits<float>::quiet_NaN());
    Tensor out = nan_tensor({128, 1, n});
    mlp.run(ConstCHW(in.data(), 7, 1, n), as_chw(out), scratch.data(), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
  }
}

TEST(KernelsSharedMlp, MaxOverGroups) {
  std::vector<BatchNormParams> bns;
  const SharedMlp mlp = make_mlp(bns);
  const Tensor in = golden("mlp_in"), ref = golden("mlp_max20_out");
  const int n = int(in.dim(-1));
  for (int threads : {1, 2}) {
    std::vector<float> scratch(mlp.scratch_floats(threads), std::numeric_limits<float>::quiet_NaN());
    Tensor out = nan_tensor({128, 15});
    // The same columns seen as 15 points x 20 neighbours.
    mlp.run_max(ConstCHW(in.data(), 7, 15, 20), 20, as_chw(out), scratch.data(), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
  }
  Tensor bad({128, 14});
  std::vector<float> scratch(mlp.scratch_floats(1));
  EXPECT_THROW(mlp.run_max(ConstCHW(in.data(), 7, 1, n), 20, as_chw(bad), scratch.data(), 1),
               std::invalid_argument);
}

TEST(KernelsSharedMlp, RejectsBrokenChain) {
  std::vector<SharedMlp::Layer> layers(2);
  layers[0] = {3, 8, std::vector<float>(24), {}, nullptr, Act::ReLU};
  layers[1] = {9, 4, std::vector<float>(36), {}, nullptr, Act::None};
  EXPECT_THROW(SharedMlp{layers}, std::invalid_argument);
  layers[1] = {8, 4, std::vector<float>(31), {}, nullptr, Act::None};
  EXPECT_THROW(SharedMlp{layers}, std::invalid_argument);
}

}  // namespace
}  // namespace mmism
