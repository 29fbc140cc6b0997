// PhaseUpConv (the depth decoder's phase conv written interleaved, with the ELU) against two
// oracles on the same phase weights: (1) bit for bit, the blocked pixel-tile conv of the 4d
// phase outputs (the same accumulation order), then a plain interleave loop and apply_act; (2)
// within float rounding, the plain direct conv and ELU in double.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "src/kernels/activation.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/phase_conv.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using kernel_test::close_to;

struct Shape {
  int in_c, d, h, w;
};

// out[o][2y+a][2x+b] = q[(2a+b)*d + o][y+a][x+b], the definition of the interleave.
std::vector<float> interleave(const std::vector<float>& q, int d, int h, int w) {
  std::vector<float> out(size_t(d) * 4 * h * w);
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int o = 0; o < d; ++o)
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x)
            out[(size_t(o) * 2 * h + 2 * y + a) * 2 * w + 2 * x + b] =
                q[((size_t(2 * a + b) * d + o) * (h + 1) + y + a) * (w + 1) + x + b];
  return out;
}

TEST(KernelsPhaseConv, MatchesPixelTilesAndDirectConv) {
  // Odd and even sizes, maps narrower and wider than a tile, d = 2 (one tile of 8 phase
  // channels) to 32; the two depth decoder levels that are large at 192x256 scaled down.
  const Shape shapes[] = {{3, 2, 1, 1}, {5, 4, 3, 5}, {8, 6, 7, 9}, {16, 16, 12, 16}, {32, 32, 11, 21}, {16, 16, 24, 32}};
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.f, 0.5f);
  for (const Shape& sh : shapes) {
    const int in_c = sh.in_c, d = sh.d, h = sh.h, w = sh.w;
    SCOPED_TRACE(std::to_string(in_c) + "->" + std::to_string(d) + " @" + std::to_string(h) + "x" + std::to_string(w));
    std::vector<float> wt(size_t(4) * d * in_c * 4), bias(size_t(4) * d), in(size_t(in_c) * (h + 2) * (w + 2));
    for (float& x : wt) x = n(rng);
    for (float& x : bias) x = n(rng);
    for (float& x : in) x = n(rng);
    const ConstCHW iv(in.data(), in_c, h + 2, w + 2);
    Conv2d::Spec s;
    s.in_c = in_c;
    s.out_c = 4 * d;
    s.kh = s.kw = 2;
    const PhaseUpConv pc(in_c, d, wt, bias);
    const size_t scratch_n = std::max(pc.scratch_floats(h, w),
                                      conv_impl::blocked_scratch_floats(s, h + 2, w + 2, h + 1, w + 1));
    std::vector<float> scratch(scratch_n + 1, std::numeric_limits<float>::quiet_NaN());
    // Oracle 1: pixel tiles into the 4d phase map, interleave, ELU.
    const std::vector<float> packed = conv_impl::pack_blocked_weight(s, wt);
    std::vector<float> q(size_t(4) * d * (h + 1) * (w + 1));
    conv_impl::blocked_conv(s, packed.data(), bias.data(), iv, CHW{q.data(), 4 * d, h + 1, w + 1},
                            scratch.data(), 1, conv_impl::BlockedScheme::PixelTiles);
    std::vector<float> exact = interleave(q, d, h, w);
    apply_act(Act::ELU, exact.data(), int64_t(exact.size()), 1);
    // Oracle 2: the plain direct conv, ELU in double.
    conv_impl::direct_conv(s, wt.data(), bias.data(), iv, CHW{q.data(), 4 * d, h + 1, w + 1}, 1);
    std::vector<float> plain = interleave(q, d, h, w);
    for (float& x : plain) x = x > 0.f ? x : float(std::expm1(double(x)));
    for (int threads : {1, 2}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      std::vector<float> out(exact.size(), std::numeric_limits<float>::quiet_NaN());  // every cell written
      pc.run(iv, CHW{out.data(), d, 2 * h, 2 * w}, scratch.data(), threads);
      EXPECT_EQ(std::memcmp(out.data(), exact.data(), sizeof(float) * out.size()), 0);
      // rel 1e-4 of max(1, |ref|): in_c * 4 products in float (<= 128 terms) stay far below it.
      EXPECT_TRUE(close_to(plain.data(), out.data(), int64_t(out.size())));
    }
  }
}

TEST(KernelsPhaseConv, RejectsBadSizes) {
  EXPECT_THROW(PhaseUpConv(4, 3, std::vector<float>(4 * 3 * 4 * 4), std::vector<float>(12)), std::invalid_argument);
  EXPECT_THROW(PhaseUpConv(4, 2, std::vector<float>(5), std::vector<float>(8)), std::invalid_argument);
  const PhaseUpConv pc(4, 2, std::vector<float>(4 * 2 * 4 * 4, 0.1f), std::vector<float>(8, 0.f));
  std::vector<float> in(4 * 5 * 6), out(2 * 6 * 8), scratch(pc.scratch_floats(3, 4) + 1);
  EXPECT_NO_THROW(pc.run(ConstCHW(in.data(), 4, 5, 6), CHW{out.data(), 2, 6, 8}, scratch.data(), 1));
  EXPECT_THROW(pc.run(ConstCHW(in.data(), 3, 5, 6), CHW{out.data(), 2, 6, 8}, scratch.data(), 1), std::invalid_argument);
  EXPECT_THROW(pc.run(ConstCHW(in.data(), 4, 5, 6), CHW{out.data(), 2, 6, 6}, scratch.data(), 1), std::invalid_argument);
  EXPECT_THROW(pc.run(ConstCHW(in.data(), 4, 5, 6), CHW{out.data(), 2, 6, 8}, nullptr, 1), std::invalid_argument);
}

}  // namespace
}  // namespace mmism
