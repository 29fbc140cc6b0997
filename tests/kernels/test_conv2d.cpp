// Conv2d against torch.nn.functional.conv2d (+ batch_norm + activation) goldens, through the
// public Conv2d (all fast paths) and the plain direct kernel (the oracle of the fast paths).
#include <gtest/gtest.h>

#include <algorithm>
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
