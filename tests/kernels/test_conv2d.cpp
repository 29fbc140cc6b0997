// Conv2d against torch.nn.functional.conv2d (+ batch_norm + activation) goldens, through the
// public Conv2d (all fast paths) and the plain direct kernel (the oracle of the fast paths).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "src/kernels/conv2d.h"
#include "src/kernels/conv2d_impl.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using namespace kernel_test;

struct Case {
  std::string name;
  Conv2d::Spec spec;
  bool has_bias = false, has_bn = false;
  float eps = 1e-5f;
  int h = 0, w = 0;
};

std::vector<Case> read_cases() {
  std::ifstream f(std::string(MMISM_GOLDEN_DIR) + "/kernels/conv_cases.txt");
  if (!f) throw std::runtime_error("conv_cases.txt missing: run ctest (golden_kernels fixture)");
  std::vector<Case> cases;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty()) continue;
    std::istringstream is(line);
    Case c;
    Conv2d::Spec& s = c.spec;
    int pm, act, b, bn;
    is >> c.name >> s.in_c >> s.out_c >> s.kh >> s.kw >> s.stride >> s.pad >> s.dilation >> s.groups >>
        pm >> act >> b >> bn >> c.eps >> c.h >> c.w;
    if (!is) throw std::runtime_error("bad conv case line: " + line);
    s.pad_mode = pm ? PadMode::Reflect : PadMode::Zero;
    s.act = Act(act);
    c.has_bias = b;
    c.has_bn = bn;
    cases.push_back(c);
  }
  return cases;
}

BatchNormParams bn_from(const std::vector<float>& rows, int c, float eps) {
  BatchNormParams bn;
  bn.gamma.assign(rows.begin(), rows.begin() + c);
  bn.beta.assign(rows.begin() + c, rows.begin() + 2 * c);
  bn.mean.assign(rows.begin() + 2 * c, rows.begin() + 3 * c);
  bn.var.assign(rows.begin() + 3 * c, rows.begin() + 4 * c);
  bn.eps = eps;
  return bn;
}

TEST(KernelsConv2d, MatchesTorchAllCases) {
  const std::vector<Case> cases = read_cases();
  ASSERT_GE(cases.size(), 20u);
  std::set<conv_impl::Path> paths;
  int channel_tile_cases = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    paths.insert(conv_impl::choose_path(c.spec));
    const Tensor in = golden("conv_" + c.name + "_in");
    const Tensor ref = golden("conv_" + c.name + "_out");
    ASSERT_TRUE(nontrivial(ref));
    const std::vector<float> w = golden_vec("conv_" + c.name + "_w");
    const std::vector<float> b = c.has_bias ? golden_vec("conv_" + c.name + "_b") : std::vector<float>{};
    BatchNormParams bn;
    if (c.has_bn) bn = bn_from(golden_vec("conv_" + c.name + "_bn"), c.spec.out_c, c.eps);
    const Conv2d conv(c.spec, w, b, c.has_bn ? &bn : nullptr);
    ASSERT_EQ(conv.out_h(c.h), ref.dim(-2));
    ASSERT_EQ(conv.out_w(c.w), ref.dim(-1));
    // Scratch pre-filled with NaN: a kernel reading a cell it never wrote fails.
    std::vector<float> scratch(conv.scratch_floats(c.h, c.w) + 1,
                               std::numeric_limits<float>::quiet_NaN());
    for (int threads : {1, 2}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      Tensor out = nan_tensor({c.spec.out_c, conv.out_h(c.h), conv.out_w(c.w)});
      conv.run(ConstCHW(in.data(), c.spec.in_c, c.h, c.w), as_chw(out), scratch.data(), threads);
      EXPECT_TRUE(close_to(ref, out.data()));
    }
    // Every kernel that supports the spec, called directly on the BN-folded weights, so each
    // one is checked on every case and not only on those its path is chosen for.
    std::vector<float> wf = w, bf = b;
    if (c.has_bn) fold_batchnorm(bn, wf, bf, c.spec.out_c);
    if (bf.empty()) bf.assign(size_t(c.spec.out_c), 0.f);
    const ConstCHW iv(in.data(), c.spec.in_c, c.h, c.w);
    const int oh = conv.out_h(c.h), ow = conv.out_w(c.w);
    const std::vector<float> blocked_w = conv_impl::blocked_supports(c.spec)
                                             ? conv_impl::pack_blocked_weight(c.spec, wf)
                                             : std::vector<float>{};
    std::vector<float> s2(std::max(conv_impl::im2col_scratch_floats(c.spec, oh, ow),
                                   conv_impl::blocked_scratch_floats(c.spec, c.h, c.w, oh, ow)) + 1,
                          std::numeric_limits<float>::quiet_NaN());
    const bool depthwise = c.spec.groups == c.spec.in_c && c.spec.groups == c.spec.out_c;
    for (int threads : {1, 2}) {
      Tensor out = nan_tensor({c.spec.out_c, oh, ow});
      conv_impl::direct_conv(c.spec, wf.data(), bf.data(), iv, as_chw(out), threads);
      EXPECT_TRUE(close_to(ref, out.data())) << "direct_conv, threads " << threads;
      out = nan_tensor({c.spec.out_c, oh, ow});
      conv_impl::im2col_gemm_conv(c.spec, wf.data(), bf.data(), iv, as_chw(out), s2.data(), threads);
      EXPECT_TRUE(close_to(ref, out.data())) << "im2col_gemm_conv, threads " << threads;
      if (conv_impl::blocked_supports(c.spec)) {
        out = nan_tensor({c.spec.out_c, oh, ow});
        conv_impl::blocked_conv(c.spec, blocked_w.data(), bf.data(), iv, as_chw(out), s2.data(), threads,
                                conv_impl::BlockedScheme::PixelTiles);
        EXPECT_TRUE(close_to(ref, out.data())) << "blocked_conv pixel tiles, threads " << threads;
        if (conv_impl::channel_tile_supports(c.spec) && ow >= 8) {
          ++channel_tile_cases;
          out = nan_tensor({c.spec.out_c, oh, ow});
          conv_impl::blocked_conv(c.spec, blocked_w.data(), bf.data(), iv, as_chw(out), s2.data(), threads,
                                  conv_impl::BlockedScheme::ChannelTiles);
          EXPECT_TRUE(close_to(ref, out.data())) << "blocked_conv channel tiles, threads " << threads;
        }
        if (depthwise) {
          out = nan_tensor({c.spec.out_c, oh, ow});
          conv_impl::depthwise_conv(c.spec, wf.data(), bf.data(), iv, as_chw(out), s2.data(), threads);
          EXPECT_TRUE(close_to(ref, out.data())) << "depthwise_conv, threads " << threads;
        }
      }
    }
  }
  EXPECT_GE(channel_tile_cases, 12);  // 6 specs x 2 thread counts at least
  // Every fast path is exercised by some case.
  for (conv_impl::Path p : {conv_impl::Path::Pointwise, conv_impl::Path::Depthwise,
                            conv_impl::Path::Blocked, conv_impl::Path::Im2col})
    EXPECT_TRUE(paths.count(p)) << "no golden case takes path " << int(p);
}

// Conv1d + BatchNorm1d + ReLU shared MLP (7 -> 64 -> 64 -> 128) on a C x 1 x N point tensor.
TEST(KernelsConv2d, SharedMlpConv1d) {
  const Tensor in = golden("mlp_in");
  const Tensor ref = golden("mlp_out");
  const int n = int(in.dim(-1));
  const int widths[] = {7, 64, 64, 128};
  std::vector<Conv2d> layers;
  for (int i = 0; i < 3; ++i) {
    Conv2d::Spec s;
    s.in_c = widths[i];
    s.out_c = widths[i + 1];
    s.act = Act::ReLU;
    const BatchNormParams bn = bn_from(golden_vec("mlp_bn" + std::to_string(i)), s.out_c, 1e-5f);
    layers.emplace_back(s, golden_vec("mlp_w" + std::to_string(i)), std::vector<float>{}, &bn);
  }
  for (int threads : {1, 2}) {
    Tensor a({7, 1, n}), b;
    std::copy(in.data(), in.data() + in.numel(), a.data());
    for (const Conv2d& l : layers) {
      b = nan_tensor({l.spec().out_c, 1, n});
      EXPECT_EQ(l.scratch_floats(1, n), 0u);  // 1x1 convs run straight on the input
      l.run(as_chw(a), as_chw(b), nullptr, threads);
      std::swap(a, b);
    }
    EXPECT_TRUE(close_to(ref, a.data())) << "threads " << threads;
  }
}

// run_residual = act(conv(in) + residual): against the plain direct kernel plus the add (the
// oracle), and bit for bit against run() without activation followed by the add and ReLU (the
// fused epilogue adds in the same order). Shapes cover full and partial 8-channel blocks, full
// tiles, a ragged tail, fewer columns than a packet, and the output-channel split of tiny maps.
TEST(KernelsConv2d, ResidualFusedInEpilogue) {
  struct Shape3 { int in_c, out_c, h, w; };
  for (const Shape3& sh : {Shape3{40, 20, 5, 7}, Shape3{16, 32, 12, 16}, Shape3{24, 12, 2, 3},
                           Shape3{400, 400, 6, 8}}) {
    Conv2d::Spec s;
    s.in_c = sh.in_c;
    s.out_c = sh.out_c;
    s.act = Act::ReLU;
    Conv2d::Spec plain = s;
    plain.act = Act::None;
    std::vector<float> w(size_t(s.out_c) * s.in_c), b(size_t(s.out_c));
    Tensor in({s.in_c, sh.h, sh.w}), res({s.out_c, sh.h, sh.w});
    for (size_t i = 0; i < w.size(); ++i) w[i] = float(int(i * 7919 % 201) - 100) * 1e-3f;
    for (size_t i = 0; i < b.size(); ++i) b[i] = float(int(i * 31 % 11) - 5) * 0.05f;
    for (int64_t i = 0; i < in.numel(); ++i) in[i] = float(int(i * 104729 % 199) - 99) * 0.01f;
    for (int64_t i = 0; i < res.numel(); ++i) res[i] = float(int(i * 613 % 97) - 48) * 0.02f;
    const Conv2d fused(s, w, b), unfused(plain, w, b);
    Tensor ref({s.out_c, sh.h, sh.w}), split({s.out_c, sh.h, sh.w});
    conv_impl::direct_conv(plain, w.data(), b.data(), as_chw(in), as_chw(ref), 1);
    unfused.run(as_chw(in), as_chw(split), nullptr, 1);
    for (int64_t i = 0; i < ref.numel(); ++i) {
      ref[i] = std::max(ref[i] + res[i], 0.f);
      split[i] = std::max(split[i] + res[i], 0.f);
    }
    ASSERT_TRUE(nontrivial(ref));
    for (int threads : {1, 2}) {
      Tensor out = nan_tensor({s.out_c, sh.h, sh.w});
      fused.run_residual(as_chw(in), as_chw(res), as_chw(out), threads);
      EXPECT_TRUE(close_to(ref, out.data())) << sh.in_c << "->" << sh.out_c << " threads " << threads;
      for (int64_t i = 0; i < out.numel(); ++i)
        ASSERT_EQ(out[i], split[i]) << "not the unfused rounding at " << i << ", threads " << threads;
    }
  }
  Conv2d::Spec k3;
  k3.in_c = k3.out_c = 4;
  k3.kh = k3.kw = 3;
  k3.pad = 1;
  const Conv2d conv3(k3, std::vector<float>(4 * 4 * 9, 0.1f), {});
  Tensor in({4, 5, 5}), out({4, 5, 5}), bad({4, 5, 4});
  EXPECT_THROW(conv3.run_residual(as_chw(in), as_chw(in), as_chw(out), 1), std::invalid_argument);
  Conv2d::Spec k1;
  k1.in_c = k1.out_c = 4;
  const Conv2d conv1(k1, std::vector<float>(16, 0.1f), {});
  EXPECT_THROW(conv1.run_residual(as_chw(in), as_chw(bad), as_chw(out), 1), std::invalid_argument);
}

// Row tiles (maps a whole number of packets wide: 16 columns with AVX-512, 8 with AVX2, 4 with
// SSE) against the flat pixel tiles bit for bit (the same steps from the same planes) and the
// direct conv; at other widths RowTiles falls back to pixel tiles. Also what Auto runs.
TEST(KernelsConv2d, RowTilesMatchPixelTiles) {
  struct RowCase { int in_c, out_c, k, h, w; PadMode pad; };
  const std::vector<RowCase> cases = {
      {224, 24, 3, 12, 16, PadMode::Reflect},  // the level-3 skip conv's form
      {470, 13, 3, 5, 8, PadMode::Reflect},    // two tap-offset chunks (470 * 9 > 4096)
      {16, 16, 2, 13, 17, PadMode::Zero},      // a split phase conv (2x2, no padding)
      {7, 8, 3, 1, 4, PadMode::Zero},          // one row
      {9, 40, 3, 2, 16, PadMode::Zero},        // fewer rows than a tile
      {5, 8, 3, 7, 8, PadMode::Zero},          // the last tile overlaps the one before
      {6, 9, 3, 4, 16, PadMode::Reflect},
      {12, 16, 3, 5, 32, PadMode::Zero},       // tiles across rows (two or more packets a row)
      {8, 24, 3, 3, 48, PadMode::Reflect},
      {4, 8, 2, 4, 33, PadMode::Zero},
  };
  for (const RowCase& c : cases) {
    Conv2d::Spec s = conv_spec(c.in_c, c.out_c, c.k, Act::ELU);
    s.pad = c.k == 2 ? 0 : 1;
    s.pad_mode = c.pad;
    std::vector<float> w(size_t(s.out_c) * s.in_c * c.k * c.k), b(size_t(s.out_c));
    for (size_t i = 0; i < w.size(); ++i) w[i] = float(int(i * 7919 % 201) - 100) * 1e-3f;
    for (size_t i = 0; i < b.size(); ++i) b[i] = float(int(i * 31 % 11) - 5) * 0.05f;
    Tensor in({c.in_c, c.h, c.w});
    for (int64_t i = 0; i < in.numel(); ++i) in[i] = float(int(i * 104729 % 199) - 99) * 0.01f;
    const Conv2d conv(s, w, b);
    const int oh = conv.out_h(c.h), ow = conv.out_w(c.w);
    const std::vector<float> packed = conv_impl::pack_blocked_weight(s, w);
    std::vector<float> scratch(conv_impl::blocked_scratch_floats(s, c.h, c.w, oh, ow) + 1, 0.f);
    Tensor ref({c.out_c, oh, ow}), pixel({c.out_c, oh, ow});
    Conv2d::Spec plain = s;
    plain.act = Act::None;
    conv_impl::direct_conv(plain, w.data(), b.data(), as_chw(in), as_chw(ref), 1);
    for (int64_t i = 0; i < ref.numel(); ++i) ref[i] = ref[i] > 0.f ? ref[i] : std::expm1(ref[i]);
    ASSERT_TRUE(nontrivial(ref));
    conv_impl::blocked_conv(s, packed.data(), b.data(), as_chw(in), as_chw(pixel), scratch.data(), 1,
                            conv_impl::BlockedScheme::PixelTiles);
    for (int threads : {1, 2}) {
      Tensor rows = nan_tensor({c.out_c, oh, ow}), aut = nan_tensor({c.out_c, oh, ow});
      conv_impl::blocked_conv(s, packed.data(), b.data(), as_chw(in), as_chw(rows), scratch.data(), threads,
                              conv_impl::BlockedScheme::RowTiles);
      std::vector<float> s2(conv.scratch_floats(c.h, c.w) + 1, 0.f);
      conv.run(as_chw(in), as_chw(aut), s2.data(), threads);
      EXPECT_TRUE(close_to(ref, rows.data())) << c.in_c << "->" << c.out_c << " " << c.h << "x" << c.w;
      for (int64_t i = 0; i < pixel.numel(); ++i) {
        ASSERT_EQ(rows[i], pixel[i]) << "row tiles at " << i << ", " << c.in_c << "->" << c.out_c << " " << c.h
                                     << "x" << c.w << ", threads " << threads;
        ASSERT_EQ(aut[i], pixel[i]) << "Auto at " << i << ", " << c.in_c << "->" << c.out_c << " " << c.h << "x"
                                    << c.w << ", threads " << threads;
      }
    }
  }
}

// The pose head's form: a 3x3 conv whose output feeds one 1x1 per slice, the hidden map never
// stored. Oracle: the same convs layer by layer (bit for bit: the same FMAs in the same order),
// and the plain direct convs (to the float32 bound of close_to).
TEST(KernelsConv2d, PointwiseTailsMatchLayerByLayer) {
  struct TailCase { int in_c, slice, h, w; PadMode pad; std::vector<int> tail_c; };
  const std::vector<TailCase> cases = {
      {64, 64, 48, 64, PadMode::Zero, {1, 2, 2, 34, 17, 2}},  // the pose head
      {13, 16, 11, 21, PadMode::Reflect, {9, 16, 3}},          // ragged tiles and blocks
      {5, 8, 4, 4, PadMode::Zero, {8, 1}},                     // smaller than one tile
      {24, 32, 7, 40, PadMode::Zero, {40}},
  };
  for (const TailCase& c : cases) {
    const int n = int(c.tail_c.size());
    Conv2d::Spec s = conv_spec(c.in_c, n * c.slice, 3, Act::ReLU);
    s.pad_mode = c.pad;
    Conv2d::Spec plain = s;
    plain.act = Act::None;
    std::vector<float> w(size_t(s.out_c) * s.in_c * 9), b(size_t(s.out_c));
    for (size_t i = 0; i < w.size(); ++i) w[i] = float(int(i * 7919 % 201) - 100) * 1e-3f;
    for (size_t i = 0; i < b.size(); ++i) b[i] = float(int(i * 31 % 11) - 5) * 0.05f;
    Tensor in({c.in_c, c.h, c.w});
    for (int64_t i = 0; i < in.numel(); ++i) in[i] = float(int(i * 104729 % 199) - 99) * 0.01f;
    const Conv2d first(s, w, b);
    std::vector<Conv2d> tails;
    const size_t nt = size_t(n);
    std::vector<std::vector<float>> tw(nt), tb(nt);
    for (int i = 0; i < n; ++i) {
      tw[i].resize(size_t(c.tail_c[i]) * c.slice);
      tb[i].resize(size_t(c.tail_c[i]));
      for (size_t k = 0; k < tw[i].size(); ++k) tw[i][k] = float(int((k + 17 * i) * 613 % 97) - 48) * 2e-3f;
      for (size_t k = 0; k < tb[i].size(); ++k) tb[i][k] = float(int(k * 13 % 7) - 3) * 0.1f;
      tails.emplace_back(conv_spec(c.slice, c.tail_c[i], 1, i % 2 ? Act::Sigmoid : Act::None), tw[i], tb[i]);
    }
    // Layer by layer, and the direct oracle of both convs.
    std::vector<float> scratch(first.scratch_floats(c.h, c.w) + 1, 0.f);
    Tensor hidden({s.out_c, c.h, c.w}), hidden_ref({s.out_c, c.h, c.w});
    first.run(as_chw(in), as_chw(hidden), scratch.data(), 1);
    conv_impl::direct_conv(plain, w.data(), b.data(), as_chw(in), as_chw(hidden_ref), 1);
    for (int64_t i = 0; i < hidden_ref.numel(); ++i) hidden_ref[i] = std::max(hidden_ref[i], 0.f);
    std::vector<Tensor> split(nt), direct(nt);
    for (int i = 0; i < n; ++i) {
      split[i] = Tensor({c.tail_c[i], c.h, c.w});
      direct[i] = Tensor({c.tail_c[i], c.h, c.w});
      const int64_t off = int64_t(i) * c.slice * c.h * c.w;
      tails[i].run(ConstCHW(hidden.data() + off, c.slice, c.h, c.w), as_chw(split[i]), nullptr, 1);
      tails[i].run(ConstCHW(hidden_ref.data() + off, c.slice, c.h, c.w), as_chw(direct[i]), nullptr, 1);
    }
    for (int threads : {1, 2, 3}) {
      std::vector<Tensor> out(nt);
      std::vector<CHW> views(nt);
      for (int i = 0; i < n; ++i) {
        out[i] = nan_tensor({c.tail_c[i], c.h, c.w});
        views[i] = as_chw(out[i]);
      }
      first.run_pointwise_tails(as_chw(in), c.slice, tails.data(), views.data(), scratch.data(), threads);
      for (int i = 0; i < n; ++i) {
        ASSERT_TRUE(nontrivial(direct[i]));
        EXPECT_TRUE(close_to(direct[i], out[i].data())) << "tail " << i << ", threads " << threads;
        for (int64_t k = 0; k < out[i].numel(); ++k)
          ASSERT_EQ(out[i][k], split[i][k]) << "tail " << i << " at " << k << " not the layer-by-layer rounding, "
                                            << c.in_c << "->" << s.out_c << " " << c.h << "x" << c.w
                                            << ", threads " << threads;
      }
    }
  }
  // Unsupported forms are errors: a slice not a multiple of 8, a tail of the wrong width, a map
  // under 16 pixels (the 1x1 convs sum such maps in scalar code).
  const Conv2d conv3(conv_spec(4, 24, 3), std::vector<float>(24 * 4 * 9, 0.1f), {});
  const Conv2d tail12(conv_spec(12, 2, 1), std::vector<float>(24, 0.1f), {});
  const Conv2d tail8(conv_spec(8, 2, 1), std::vector<float>(16, 0.1f), {});
  Tensor in({4, 5, 5}), o1({2, 5, 5}), o2({2, 5, 5}), o3({2, 5, 5});
  std::vector<float> scratch(conv3.scratch_floats(5, 5));
  const Conv2d t12[2] = {tail12, tail12}, t8[3] = {tail8, tail12, tail8};
  CHW outs[3] = {as_chw(o1), as_chw(o2), as_chw(o3)};
  EXPECT_THROW(conv3.run_pointwise_tails(as_chw(in), 12, t12, outs, scratch.data(), 1), std::invalid_argument);
  EXPECT_THROW(conv3.run_pointwise_tails(as_chw(in), 8, t8, outs, scratch.data(), 1), std::invalid_argument);
  const Conv2d t8s[3] = {tail8, tail8, tail8};
  EXPECT_NO_THROW(conv3.run_pointwise_tails(as_chw(in), 8, t8s, outs, scratch.data(), 1));
  Tensor in_small({4, 3, 5}), s1({2, 3, 5}), s2({2, 3, 5}), s3({2, 3, 5});
  CHW small[3] = {as_chw(s1), as_chw(s2), as_chw(s3)};
  EXPECT_THROW(conv3.run_pointwise_tails(as_chw(in_small), 8, t8s, small, scratch.data(), 1), std::invalid_argument);
}

TEST(KernelsConv2d, RejectsBadSizes) {
  Conv2d::Spec s;
  s.in_c = 4;
  s.out_c = 6;
  s.kh = s.kw = 3;
  s.pad = 1;
  EXPECT_THROW(Conv2d(s, std::vector<float>(10), {}), std::invalid_argument);
  EXPECT_THROW(Conv2d(s, std::vector<float>(6 * 4 * 9), std::vector<float>(5)), std::invalid_argument);
  s.groups = 4;  // out_c 6 not divisible by 4
  EXPECT_THROW(Conv2d(s, std::vector<float>(6 * 9), {}), std::invalid_argument);
  s.groups = 1;
  const Conv2d conv(s, std::vector<float>(6 * 4 * 9, 0.1f), {});
  Tensor in({3, 5, 5}), out({6, 5, 5});
  std::vector<float> scratch(conv.scratch_floats(5, 5));
  EXPECT_THROW(conv.run(as_chw(in), as_chw(out), scratch.data(), 1), std::invalid_argument);
  Tensor in4({4, 5, 5}), out_bad({6, 4, 5});
  EXPECT_THROW(conv.run(as_chw(in4), as_chw(out_bad), scratch.data(), 1), std::invalid_argument);
  s.pad_mode = PadMode::Reflect;
  s.pad = 2;
  const Conv2d refl(s, std::vector<float>(6 * 4 * 9, 0.1f), {});
  Tensor in2({4, 2, 2}), out2({6, 4, 4});
  std::vector<float> scratch2(refl.scratch_floats(2, 2));
  EXPECT_THROW(refl.run(as_chw(in2), as_chw(out2), scratch2.data(), 1), std::invalid_argument);
}

TEST(KernelsConv2d, FlopsCountsMacsTwice) {
  Conv2d::Spec s;
  s.in_c = 32;
  s.out_c = 32;
  s.kh = s.kw = 3;
  s.pad = 1;
  s.stride = 2;
  s.groups = 2;
  const Conv2d conv(s, std::vector<float>(32 * 16 * 9), {});
  EXPECT_EQ(conv.out_h(96), 48);
  EXPECT_DOUBLE_EQ(conv.flops(96, 128), 2.0 * 32 * 16 * 9 * 48 * 64);
}

}  // namespace
}  // namespace mmism
