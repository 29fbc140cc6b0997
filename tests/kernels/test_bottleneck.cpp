// The bottleneck block as one kernel (src/kernels/bottleneck.h: by bands of rows, what RegNet's
// stages 1-2 run, and by groups, stages 3-4) against its oracle, the same block layer by layer
// through Conv2d (f.a, f.b, then the projection's subsample + f.c, or f.c with the residual):
// bit for bit, at 1 to 3 threads (the bands also with scratch for fewer threads than asked),
// and the plain direct conv chain within float rounding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "src/kernels/bottleneck.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/shifted_planes.h"
#include "src/kernels/subsample.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using kernel_test::close_to;

struct Case {
  int c_in, w, h, wd, stride;  // block input channels, block width, input size, f.b stride
};

std::vector<float> randn(size_t n, std::mt19937& rng, float sd) {
  std::normal_distribution<float> d(0.f, sd);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

// The layer-by-layer block with the given runner for each conv (Conv2d::run or direct_conv).
struct Block {
  Conv2d::Spec sa, sb, sc;
  std::vector<float> wa, ba, wb, bb, wc, bc;
  Conv2d a, b, c;
  bool proj;
  Block(const Case& k, std::mt19937& rng) : proj(k.stride != 1 || k.c_in != k.w) {
    sa = conv_spec(k.c_in, k.w, 1, Act::ReLU);
    sb = conv_spec(k.w, k.w, 3, Act::ReLU, k.stride, k.w / 16);
    const int kc = k.w + (proj ? k.c_in : 0);
    sc = conv_spec(kc, proj ? k.w : k.c_in, 1, Act::ReLU);
    wa = randn(size_t(k.w) * k.c_in, rng, 0.3f), ba = randn(k.w, rng, 0.2f);
    wb = randn(size_t(k.w) * 16 * 9, rng, 0.15f), bb = randn(k.w, rng, 0.2f);
    wc = randn(size_t(sc.out_c) * kc, rng, 0.2f), bc = randn(sc.out_c, rng, 0.2f);
    a = Conv2d(sa, wa, ba);
    b = Conv2d(sb, wb, bb);
    c = Conv2d(sc, wc, bc);
  }
  BottleneckConvs convs() const { return BottleneckConvs{&a, &b, &c, proj}; }
  // direct: the plain direct conv for every layer (the oracle of the fast paths).
  void layers(ConstCHW x, CHW out, bool direct, int threads) const {
    const int oh = b.out_h(x.h), ow = b.out_w(x.w);
    std::vector<float> fa(size_t(sa.out_c) * x.h * x.w), st(size_t(sc.in_c) * oh * ow);
    std::vector<float> scratch(std::max({a.scratch_floats(x.h, x.w), b.scratch_floats(x.h, x.w),
                                         c.scratch_floats(oh, ow)}) + 1);
    const CHW av{fa.data(), sa.out_c, x.h, x.w}, fb{st.data(), sb.out_c, oh, ow};
    if (direct) {
      conv_impl::direct_conv(sa, wa.data(), ba.data(), x, av, 1);
      conv_impl::direct_conv(sb, wb.data(), bb.data(), av, fb, 1);
    } else {
      a.run(x, av, scratch.data(), threads);
      b.run(av, fb, scratch.data(), threads);
    }
    if (proj) {
      subsample(x, sb.stride, CHW{st.data() + fb.numel(), sa.in_c, oh, ow}, 1);
      const CHW stacked{st.data(), sc.in_c, oh, ow};
      if (direct)
        conv_impl::direct_conv(sc, wc.data(), bc.data(), stacked, out, 1);
      else
        c.run(stacked, out, scratch.data(), threads);
    } else if (direct) {
      Conv2d::Spec lin = sc;
      lin.act = Act::None;
      conv_impl::direct_conv(lin, wc.data(), bc.data(), fb, out, 1);
      for (int64_t i = 0; i < out.numel(); ++i) out.data[i] = std::max(0.f, out.data[i] + x.data[i]);
    } else {
      c.run_residual(fb, x, out, threads);
    }
  }
};

TEST(KernelsBottleneck, MatchesLayerByLayer) {
  // RegNet's blocks at their sizes (stages 1-4) and smaller, odd heights (a short last band,
  // an input row past the image for stride 2), widths that leave ragged column tiles, group
  // counts the threads do not divide.
  const Case cases[] = {{32, 32, 96, 128, 2}, {32, 64, 48, 64, 2}, {64, 64, 24, 32, 1},  {64, 160, 24, 32, 2},
                        {160, 160, 12, 16, 1}, {160, 400, 12, 16, 2}, {400, 400, 6, 8, 1}, {16, 32, 13, 40, 2},
                        {32, 32, 7, 24, 1},    {48, 32, 10, 32, 2},   {48, 80, 5, 16, 2}};
  std::mt19937 rng(5);
  for (const Case& k : cases) {
    SCOPED_TRACE(std::to_string(k.c_in) + "->" + std::to_string(k.w) + " @" + std::to_string(k.h) + "x" +
                 std::to_string(k.wd) + " s" + std::to_string(k.stride));
    const Block blk(k, rng);
    ASSERT_TRUE(bottleneck_supports(blk.convs(), k.h, k.wd));
    const std::vector<float> x = randn(size_t(k.c_in) * k.h * k.wd, rng, 1.f);
    const ConstCHW xv(x.data(), k.c_in, k.h, k.wd);
    const int oh = blk.b.out_h(k.h), ow = blk.b.out_w(k.wd);
    const size_t n = size_t(blk.sc.out_c) * oh * ow;
    std::vector<float> want(n), plain(n);
    blk.layers(xv, CHW{want.data(), blk.sc.out_c, oh, ow}, false, 1);
    blk.layers(xv, CHW{plain.data(), blk.sc.out_c, oh, ow}, true, 1);
    EXPECT_TRUE(close_to(plain.data(), want.data(), int64_t(n)));
    const size_t per = bottleneck_rows_thread_floats(blk.convs(), k.h, k.wd);
    for (int threads : {1, 2, 3}) {
      const int oc = blk.sc.out_c;
      for (size_t fit : {size_t(1), size_t(3)}) {  // scratch for one thread, or for three
        if (ow < 16 || k.wd < 16) break;  // bands need a packet of columns
        SCOPED_TRACE("rows, threads " + std::to_string(threads) + ", scratch for " + std::to_string(fit));
        std::vector<float> scratch(per * fit, std::numeric_limits<float>::quiet_NaN());
        std::vector<float> out(n, std::numeric_limits<float>::quiet_NaN());  // every value written
        bottleneck_rows(blk.convs(), xv, CHW{out.data(), oc, oh, ow}, scratch.data(), scratch.size(), threads);
        EXPECT_EQ(std::memcmp(out.data(), want.data(), sizeof(float) * n), 0);
      }
      if (ow >= 16 && k.wd >= 16) {  // the buffers a stride of two buffers apart, room for three
        SCOPED_TRACE("rows, threads " + std::to_string(threads) + ", strided buffers");
        std::vector<float> scratch(4 * per + per, std::numeric_limits<float>::quiet_NaN());
        std::vector<float> out(n, std::numeric_limits<float>::quiet_NaN());
        bottleneck_rows(blk.convs(), xv, CHW{out.data(), oc, oh, ow}, scratch.data(), scratch.size(), threads,
                        2 * per);
        EXPECT_EQ(std::memcmp(out.data(), want.data(), sizeof(float) * n), 0);
      }
      SCOPED_TRACE("groups, threads " + std::to_string(threads));
      std::vector<float> scratch(bottleneck_groups_floats(blk.convs(), k.h, k.wd),
                                 std::numeric_limits<float>::quiet_NaN());
      std::vector<float> out(n, std::numeric_limits<float>::quiet_NaN());
      bottleneck_groups(blk.convs(), xv, CHW{out.data(), oc, oh, ow}, scratch.data(), scratch.size(), threads);
      EXPECT_EQ(std::memcmp(out.data(), want.data(), sizeof(float) * n), 0);
    }
  }
}

TEST(KernelsBottleneck, ChainMatchesBlockByBlock) {
  // A stage as one team: a projection block, then identity blocks ping-ponging between two
  // buffers (as RegNet's stages 3-4), against the layer-by-layer blocks one after another.
  std::mt19937 rng(7);
  for (const Case& first : {Case{160, 400, 12, 16, 2}, Case{64, 160, 24, 32, 2}, Case{48, 80, 5, 16, 2}}) {
    SCOPED_TRACE(std::to_string(first.c_in) + "->" + std::to_string(first.w));
    const int oh = (first.h + 1) / 2, ow = (first.wd + 1) / 2, w = first.w;
    std::vector<Block> blocks;
    blocks.emplace_back(first, rng);
    for (int i = 0; i < 3; ++i) blocks.emplace_back(Case{w, w, oh, ow, 1}, rng);
    const std::vector<float> x = randn(size_t(first.c_in) * first.h * first.wd, rng, 1.f);
    const ConstCHW xv(x.data(), first.c_in, first.h, first.wd);
    const size_t n = size_t(w) * oh * ow;
    std::vector<float> want(n), tmp(n);
    ConstCHW in = xv;
    for (size_t i = 0; i < blocks.size(); ++i) {
      std::vector<float>& dst = i % 2 ? want : tmp;  // the last (i = 3) lands in want
      blocks[i].layers(in, CHW{dst.data(), w, oh, ow}, false, 1);
      in = ConstCHW(dst.data(), w, oh, ow);
    }
    size_t floats = 0;
    for (size_t i = 0; i < blocks.size(); ++i)
      floats = std::max(floats, bottleneck_groups_floats(blocks[i].convs(), i ? oh : first.h, i ? ow : first.wd));
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      std::vector<float> scratch(floats, std::numeric_limits<float>::quiet_NaN());
      std::vector<float> out(n, std::numeric_limits<float>::quiet_NaN()), ping(n, std::numeric_limits<float>::quiet_NaN());
      std::vector<BottleneckStep> steps;
      ConstCHW sx = xv;
      for (size_t i = 0; i < blocks.size(); ++i) {
        const CHW dst{(i % 2 ? out : ping).data(), w, oh, ow};
        steps.push_back(BottleneckStep{blocks[i].convs(), sx, dst});
        sx = dst;
      }
      bottleneck_groups_chain(steps.data(), int(steps.size()), scratch.data(), scratch.size(), threads);
      EXPECT_EQ(std::memcmp(out.data(), want.data(), sizeof(float) * n), 0);
      // A step that does not fit throws before any block runs.
      std::fill(out.begin(), out.end(), 0.f);
      steps.back().out.c = w + 1;
      EXPECT_THROW(bottleneck_groups_chain(steps.data(), int(steps.size()), scratch.data(), scratch.size(), threads),
                   std::invalid_argument);
      EXPECT_EQ(std::count(out.begin(), out.end(), 0.f), int64_t(n));
    }
  }
}

TEST(KernelsBottleneck, ShiftedPlanesMatchConv2d) {
  // f.b on shifted planes (what the groups schedule runs on stage 3's maps) against Conv2d::run
  // of the same grouped conv, bit for bit: ragged pixel counts (packets of 3, of 1, an
  // overlapping last packet), one row, one group, 8-channel groups; planes and output start NaN.
  struct Shape { int c, groups, h, w; };
  std::mt19937 rng(8);
  for (const Shape& k : {Shape{160, 10, 12, 16}, Shape{32, 2, 7, 24}, Shape{48, 3, 5, 5}, Shape{64, 4, 3, 7},
                         Shape{16, 1, 1, 16}, Shape{32, 4, 9, 11}}) {
    SCOPED_TRACE(std::to_string(k.c) + "/" + std::to_string(k.groups) + " @" + std::to_string(k.h) + "x" +
                 std::to_string(k.w));
    const Conv2d::Spec s = conv_spec(k.c, k.c, 3, Act::ReLU, 1, k.groups);
    ASSERT_TRUE(shifted::supports(s));
    const Conv2d conv(s, randn(size_t(k.c) * (k.c / k.groups) * 9, rng, 0.15f), randn(k.c, rng, 0.2f));
    const std::vector<float> x = randn(size_t(k.c) * k.h * k.w, rng, 1.f);
    const size_t n = size_t(k.c) * k.h * k.w;
    std::vector<float> want(n), scratch(conv.scratch_floats(k.h, k.w) + 1);
    conv.run(ConstCHW(x.data(), k.c, k.h, k.w), CHW{want.data(), k.c, k.h, k.w}, scratch.data(), 1);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> planes(size_t(3 * k.c) * shifted::plane_floats(k.h, k.w), nan), out(n, nan);
    for (int ch = 0; ch < k.c; ++ch) {
      std::copy_n(x.data() + size_t(ch) * k.h * k.w, k.h * k.w, shifted::interior(planes.data(), ch, k.h, k.w));
      shifted::complete(planes.data(), ch, k.h, k.w);
    }
    // Two calls over the groups, as two threads split them.
    const int half = k.groups / 2;
    shifted::conv(s, conv.packed_weight(), conv.folded_bias(), planes.data(), k.h, k.w, out.data(), k.h * k.w, 0, half);
    shifted::conv(s, conv.packed_weight(), conv.folded_bias(), planes.data(), k.h, k.w, out.data(), k.h * k.w, half,
                  k.groups);
    EXPECT_EQ(std::memcmp(out.data(), want.data(), sizeof(float) * n), 0);
  }
  EXPECT_FALSE(shifted::supports(conv_spec(32, 32, 3, Act::ReLU, 2, 2)));  // stride 2
  EXPECT_FALSE(shifted::supports(conv_spec(32, 32, 5, Act::ReLU, 1, 2)));  // 5x5
}

TEST(KernelsBottleneck, RejectsWhatItDoesNotCompute) {
  std::mt19937 rng(6);
  const Block blk(Case{32, 32, 24, 32, 2}, rng);
  std::vector<float> x(32 * 24 * 32), out(32 * 12 * 16), scratch(1);
  const ConstCHW xv(x.data(), 32, 24, 32);
  // Too little scratch, and an output of the wrong shape: errors, nothing written.
  EXPECT_THROW(bottleneck_rows(blk.convs(), xv, CHW{out.data(), 32, 12, 16}, scratch.data(), 1, 1),
               std::invalid_argument);
  std::vector<float> big(bottleneck_rows_thread_floats(blk.convs(), 24, 32));
  EXPECT_THROW(bottleneck_rows(blk.convs(), xv, CHW{out.data(), 32, 11, 16}, big.data(), big.size(), 1),
               std::invalid_argument);
  // A thread stride below one buffer, or off the 64-byte alignment of the planes.
  EXPECT_THROW(bottleneck_rows(blk.convs(), xv, CHW{out.data(), 32, 12, 16}, big.data(), big.size(), 2,
                               big.size() - 16),
               std::invalid_argument);
  EXPECT_THROW(bottleneck_rows(blk.convs(), xv, CHW{out.data(), 32, 12, 16}, big.data(), big.size(), 2,
                               big.size() + 1),
               std::invalid_argument);
  EXPECT_THROW(bottleneck_groups(blk.convs(), xv, CHW{out.data(), 32, 12, 16}, scratch.data(), 1, 2),
               std::invalid_argument);
  // A 5x5 f.b is not a bottleneck of this form.
  Conv2d::Spec s5 = conv_spec(32, 32, 5, Act::ReLU, 2, 2);
  const Conv2d b5(s5, std::vector<float>(32 * 16 * 25, 0.f), {});
  EXPECT_FALSE(bottleneck_supports(BottleneckConvs{&blk.a, &b5, &blk.c, true}, 24, 32));
}

}  // namespace
}  // namespace mmism
