// The one-output-channel conv by row blocks (conv2d_one_channel.cpp, what Conv2d runs for the
// disparity conv) against its oracles: bit for bit the flat one-channel tiles of the blocked
// path, and within float rounding the plain direct conv. (The torch golden "reflect_sigmoid"
// of test_conv2d covers it through Conv2d too.)
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/kernels/conv2d_impl.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using kernel_test::close_to;

struct Case {
  int in_c, k, h, w;
  PadMode mode;
  Act act;
};

TEST(KernelsOneChannel, RowBlocksMatchFlatTilesAndDirectConv) {
  // Rows not a multiple of the block, widths below, at and above a packet and a tile, zero and
  // reflection padding; the last is the disparity conv at a quarter of its size.
  const Case cases[] = {{1, 3, 1, 1, PadMode::Zero, Act::None},     {3, 3, 5, 7, PadMode::Reflect, Act::Sigmoid},
                        {4, 3, 1, 20, PadMode::Zero, Act::ReLU},    {7, 3, 9, 33, PadMode::Zero, Act::None},
                        {2, 3, 6, 70, PadMode::Reflect, Act::None}, {16, 3, 11, 17, PadMode::Reflect, Act::Sigmoid},
                        {16, 3, 48, 64, PadMode::Reflect, Act::Sigmoid}};
  std::mt19937 rng(11);
  std::normal_distribution<float> n(0.f, 0.5f);
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.in_c) + "ch k" + std::to_string(c.k) + " @" + std::to_string(c.h) + "x" +
                 std::to_string(c.w) + (c.mode == PadMode::Reflect ? " reflect" : " zero"));
    Conv2d::Spec s = conv_spec(c.in_c, 1, c.k, c.act);
    s.pad_mode = c.mode;
    if (c.mode == PadMode::Reflect && (s.pad >= c.h || s.pad >= c.w)) continue;
    ASSERT_TRUE(conv_impl::one_channel_rows_supports(s));
    std::vector<float> wt(size_t(c.in_c) * c.k * c.k), bias{n(rng)}, in(size_t(c.in_c) * c.h * c.w);
    for (float& x : wt) x = n(rng);
    for (float& x : in) x = n(rng);
    const ConstCHW iv(in.data(), c.in_c, c.h, c.w);
    const Conv2d conv(s, wt, bias);
    const std::vector<float> packed = conv_impl::pack_blocked_weight(s, wt);
    const size_t planes = conv_impl::blocked_scratch_floats(s, c.h, c.w, c.h, c.w);
    std::vector<float> scratch(std::max(planes, conv.scratch_floats(c.h, c.w)) + 1,
                               std::numeric_limits<float>::quiet_NaN());
    const size_t npix = size_t(c.h) * c.w;
    std::vector<float> flat(npix), plain(npix);
    conv_impl::blocked_conv(s, packed.data(), bias.data(), iv, CHW{flat.data(), 1, c.h, c.w}, scratch.data(), 1,
                            conv_impl::BlockedScheme::PixelTiles);
    conv_impl::direct_conv(s, wt.data(), bias.data(), iv, CHW{plain.data(), 1, c.h, c.w}, 1);
    // The row blocks called directly, with a ring per thread (Conv2d takes them only where the
    // rings fit in its planes' scratch, i.e. all but the tiniest maps).
    std::vector<float> rings(3 * conv_impl::one_channel_rows_floats(s, c.w), std::numeric_limits<float>::quiet_NaN());
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      std::vector<float> out(npix, std::numeric_limits<float>::quiet_NaN());  // every pixel written
      conv_impl::one_channel_rows_conv(s, packed.data(), bias.data(), iv, CHW{out.data(), 1, c.h, c.w},
                                       rings.data(), threads);
      EXPECT_EQ(std::memcmp(out.data(), flat.data(), sizeof(float) * npix), 0);
      EXPECT_TRUE(close_to(plain.data(), out.data(), int64_t(npix)));  // <= 400 float products
      {  // through Conv2d: the row blocks wherever the rings fit in its scratch
        std::fill(out.begin(), out.end(), std::numeric_limits<float>::quiet_NaN());
        conv.run(iv, CHW{out.data(), 1, c.h, c.w}, scratch.data(), threads);
        EXPECT_EQ(std::memcmp(out.data(), flat.data(), sizeof(float) * npix), 0);
      }
    }
  }
}

}  // namespace
}  // namespace mmism
