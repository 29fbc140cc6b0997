// weighted_fusion against the plain per-pixel loop of its definition (nearest x2 as src[y/2][x/2],
// the max-pool over the in-range cells of the 3x3 window): the same products and sums in the same
// order, so the results must be identical.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "src/kernels/activation.h"
#include "src/kernels/weighted_fusion.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using namespace kernel_test;

float sample(const Tensor& t, Resample how, int c, int y, int x) {
  const int h = int(t.dim(1)), w = int(t.dim(2));
  const float* p = t.data() + int64_t(c) * h * w;
  if (how == Resample::Same) return p[y * w + x];
  if (how == Resample::NearestUp2) return p[(y / 2) * w + x / 2];
  float m = -INFINITY;
  for (int yy = 2 * y - 1; yy <= 2 * y + 1; ++yy)
    for (int xx = 2 * x - 1; xx <= 2 * x + 1; ++xx)
      if (yy >= 0 && yy < h && xx >= 0 && xx < w) m = std::max(m, p[yy * w + xx]);
  return m;
}

Tensor plain_fusion(const std::vector<Tensor>& x, const std::vector<Resample>& how,
                    const std::vector<float>& wt, int C, int H, int W, Act act) {
  Tensor out({C, H, W});
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < H; ++y)
      for (int xo = 0; xo < W; ++xo) {
        float acc = wt[0] * sample(x[0], how[0], c, y, xo);
        for (size_t i = 1; i < x.size(); ++i) acc += wt[i] * sample(x[i], how[i], c, y, xo);
        out[(int64_t(c) * H + y) * W + xo] = acc;
      }
  apply_act(act, out.data(), out.numel(), 1);
  return out;
}

Tensor random_map(int c, int h, int w, std::mt19937& rng) {
  std::normal_distribution<float> n(0.f, 1.f);
  Tensor t({c, h, w});
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = n(rng);
  return t;
}

void check(const std::vector<Resample>& how, int C, int H, int W, Act act) {
  std::mt19937 rng(7);
  std::vector<Tensor> x;
  std::vector<float> wt;
  std::vector<FusionInput> in;
  for (Resample r : how) {
    const int h = r == Resample::Same ? H : r == Resample::NearestUp2 ? H / 2 : 2 * H;
    const int w = r == Resample::Same ? W : r == Resample::NearestUp2 ? W / 2 : 2 * W;
    x.push_back(random_map(C, h, w, rng));
    wt.push_back(std::uniform_real_distribution<float>(0.05f, 0.6f)(rng));
  }
  for (size_t i = 0; i < how.size(); ++i) in.push_back({as_chw(x[i]), how[i], wt[i]});
  const Tensor ref = plain_fusion(x, how, wt, C, H, W, act);
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor({C, H, W});
    weighted_fusion(in.data(), int(in.size()), as_chw(out), act, threads);
    EXPECT_TRUE(close_to(ref, out.data(), 0.0)) << "threads " << threads;
  }
}

TEST(KernelsFusion, MatchesPlainLoop) {
  using R = Resample;
  for (int W : {8, 16, 64, 6}) {  // one packet, a row of packets, several, less than a packet
    SCOPED_TRACE("W " + std::to_string(W));
    check({R::Same, R::NearestUp2}, 5, 6, W, Act::SiLU);
    check({R::Same, R::Same, R::MaxPool3s2}, 5, 6, W, Act::SiLU);
    check({R::Same, R::MaxPool3s2}, 3, 1, W, Act::SiLU);
    check({R::MaxPool3s2, R::NearestUp2, R::Same}, 4, 4, W, Act::None);
  }
}

TEST(KernelsFusion, RejectsMismatchedSizes) {
  Tensor a({2, 4, 8}), b({2, 4, 8}), out({2, 4, 8});
  a.fill(0.f);
  b.fill(0.f);
  FusionInput in[2] = {{as_chw(a), Resample::Same, 1.f}, {as_chw(b), Resample::NearestUp2, 1.f}};
  EXPECT_THROW(weighted_fusion(in, 2, as_chw(out), Act::None, 1), std::invalid_argument);
  in[1].how = Resample::Same;
  Tensor narrow({2, 4, 7});
  EXPECT_THROW(weighted_fusion(in, 2, as_chw(narrow), Act::None, 1), std::invalid_argument);
  EXPECT_THROW(weighted_fusion(in, 0, as_chw(out), Act::None, 1), std::invalid_argument);
}

}  // namespace
}  // namespace mmism
