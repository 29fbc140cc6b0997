// The stem conv by output rows (conv2d_stem.cpp, what Conv2d runs for RegNet's 3 -> 32, 3x3
// stride 2) against its oracles: bit for bit the blocked path's pixel tiles and channel tiles,
// and within float rounding the plain direct conv.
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
  int in_c, out_c, h, w;
  Act act;
};

TEST(KernelsStem, RowsMatchBlockedTilesAndDirectConv) {
  // RegNet's stem, the sparse-depth branch's 2-channel input, odd sizes (an input row and column
  // past the image), widths that end in a ragged packet, 1 and 4 channels.
  const Case cases[] = {{3, 32, 192, 256, Act::ReLU}, {2, 16, 48, 64, Act::ReLU}, {3, 8, 33, 45, Act::None},
                        {1, 24, 7, 40, Act::ReLU},    {4, 32, 10, 34, Act::ELU},  {3, 16, 2, 32, Act::None}};
  std::mt19937 rng(13);
  std::normal_distribution<float> n(0.f, 0.5f);
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.in_c) + "->" + std::to_string(c.out_c) + " @" + std::to_string(c.h) + "x" +
                 std::to_string(c.w));
    const Conv2d::Spec s = conv_spec(c.in_c, c.out_c, 3, c.act, 2);
    const Conv2d conv(s, std::vector<float>(size_t(c.out_c) * c.in_c * 9, 0.f), {});
    const int oh = conv.out_h(c.h), ow = conv.out_w(c.w);
    ASSERT_TRUE(conv_impl::stem_rows_supports(s, ow));
    std::vector<float> wt(size_t(c.out_c) * c.in_c * 9), bias(c.out_c), in(size_t(c.in_c) * c.h * c.w);
    for (float& x : wt) x = n(rng);
    for (float& x : bias) x = n(rng);
    for (float& x : in) x = n(rng);
    const ConstCHW iv(in.data(), c.in_c, c.h, c.w);
    const std::vector<float> packed = conv_impl::pack_blocked_weight(s, wt);
    const size_t nout = size_t(c.out_c) * oh * ow;
    std::vector<float> scratch(conv_impl::blocked_scratch_floats(s, c.h, c.w, oh, ow) + 1);
    std::vector<float> pixel(nout), channel(nout), plain(nout);
    conv_impl::blocked_conv(s, packed.data(), bias.data(), iv, CHW{pixel.data(), c.out_c, oh, ow}, scratch.data(),
                            1, conv_impl::BlockedScheme::PixelTiles);
    conv_impl::blocked_conv(s, packed.data(), bias.data(), iv, CHW{channel.data(), c.out_c, oh, ow},
                            scratch.data(), 1, conv_impl::BlockedScheme::ChannelTiles);
    conv_impl::direct_conv(s, wt.data(), bias.data(), iv, CHW{plain.data(), c.out_c, oh, ow}, 1);
    EXPECT_EQ(std::memcmp(pixel.data(), channel.data(), sizeof(float) * nout), 0);
    EXPECT_TRUE(close_to(plain.data(), pixel.data(), int64_t(nout)));
    std::vector<float> rings(3 * conv_impl::stem_rows_floats(s, ow), std::numeric_limits<float>::quiet_NaN());
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      std::vector<float> out(nout, std::numeric_limits<float>::quiet_NaN());  // every value written
      conv_impl::stem_rows_conv(s, packed.data(), bias.data(), iv, CHW{out.data(), c.out_c, oh, ow}, rings.data(),
                                threads);
      EXPECT_EQ(std::memcmp(out.data(), pixel.data(), sizeof(float) * nout), 0);
      // Through the blocked path's automatic choice (the rows, whenever the rings fit).
      std::fill(out.begin(), out.end(), std::numeric_limits<float>::quiet_NaN());
      conv_impl::blocked_conv(s, packed.data(), bias.data(), iv, CHW{out.data(), c.out_c, oh, ow}, scratch.data(),
                              threads);
      EXPECT_EQ(std::memcmp(out.data(), pixel.data(), sizeof(float) * nout), 0);
    }
  }
}

}  // namespace
}  // namespace mmism
