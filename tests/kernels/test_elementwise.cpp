// BatchNorm, activations, softmax, concat, add, L2-normalise and spatial mean vs torch goldens;
// the subsampling and the depth decoder's interleave against their definitions.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "src/kernels/activation.h"
#include "src/kernels/elementwise.h"
#include "src/kernels/subsample.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using namespace kernel_test;

CHW view(Tensor& t) { return as_chw(t); }
Tensor copy_of(const Tensor& t) { return Tensor(t); }

// Pure indexing: exact against the definition dst[c][i][j] = src[c][s*i][s*j], for the RegNet
// shapes (stride 2, even and odd sizes), a large map (split over threads) and stride 1 and 3.
TEST(KernelsElementwise, Subsample) {
  struct Case { int c, h, w, s; };
  for (const Case& k : {Case{32, 96, 128, 2}, Case{160, 12, 16, 2}, Case{5, 7, 9, 2}, Case{3, 10, 11, 3},
                        Case{4, 6, 5, 1}}) {
    Tensor src({k.c, k.h, k.w});
    for (int64_t i = 0; i < src.numel(); ++i) src[i] = float(i % 1009) - 500.f;
    const int oh = (k.h - 1) / k.s + 1, ow = (k.w - 1) / k.s + 1;
    for (int threads : {1, 2}) {
      Tensor dst = nan_tensor({k.c, oh, ow});
      subsample(as_chw(src), k.s, view(dst), threads);
      for (int c = 0; c < k.c; ++c)
        for (int i = 0; i < oh; ++i)
          for (int j = 0; j < ow; ++j)
            ASSERT_EQ(dst[(int64_t(c) * oh + i) * ow + j], src[(int64_t(c) * k.h + k.s * i) * k.w + k.s * j])
                << k.c << "x" << k.h << "x" << k.w << " s" << k.s << " at " << c << "," << i << "," << j;
    }
  }
  Tensor src({2, 5, 5}), big({2, 4, 3}), chans({3, 3, 3});
  EXPECT_THROW(subsample(as_chw(src), 2, view(big), 1), std::invalid_argument);  // 2 * 3 >= 5 rows
  EXPECT_THROW(subsample(as_chw(src), 2, view(chans), 1), std::invalid_argument);
  EXPECT_THROW(subsample(as_chw(src), 0, view(chans), 1), std::invalid_argument);
}

TEST(KernelsElementwise, BatchNorm) {
  const Tensor in = golden("bn_in"), ref = golden("bn_out");
  const std::vector<float> p = golden_vec("bn_params");
  const int c = int(in.dim(0));
  BatchNormParams bn;
  bn.gamma.assign(p.begin(), p.begin() + c);
  bn.beta.assign(p.begin() + c, p.begin() + 2 * c);
  bn.mean.assign(p.begin() + 2 * c, p.begin() + 3 * c);
  bn.var.assign(p.begin() + 3 * c, p.begin() + 4 * c);
  bn.eps = 1e-3f;
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor(in.shape());
    batchnorm(bn, as_chw(in), view(out), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
    Tensor inplace = copy_of(in);  // out may alias in
    batchnorm(bn, as_chw(inplace), view(inplace), threads);
    EXPECT_TRUE(close_to(ref, inplace.data())) << "in place, threads " << threads;
  }
  BatchNormParams bad = bn;
  bad.var.pop_back();
  Tensor out(in.shape());
  EXPECT_THROW(batchnorm(bad, as_chw(in), view(out), 1), std::invalid_argument);
}

TEST(KernelsElementwise, Activations) {
  const Tensor in = golden("act_in");
  const std::pair<const char*, Act> acts[] = {
      {"relu", Act::ReLU}, {"elu", Act::ELU}, {"silu", Act::SiLU}, {"sigmoid", Act::Sigmoid}};
  for (auto [name, act] : acts) {
    const Tensor ref = golden(std::string("act_") + name + "_out");
    for (int threads : {1, 2}) {
      Tensor x = copy_of(in);
      apply_act(act, x.data(), x.numel(), threads);
      EXPECT_TRUE(close_to(ref, x.data())) << name << ", threads " << threads;
    }
  }
  Tensor x = copy_of(in);
  apply_act(Act::None, x.data(), x.numel(), 2);
  EXPECT_EQ(std::memcmp(x.data(), in.data(), sizeof(float) * size_t(in.numel())), 0);
}

TEST(KernelsElementwise, SoftmaxChannels) {
  const Tensor in = golden("softmax_in"), ref = golden("softmax_out");
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor(in.shape());
    softmax_channels(as_chw(in), view(out), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
    Tensor inplace = copy_of(in);
    softmax_channels(as_chw(inplace), view(inplace), threads);
    EXPECT_TRUE(close_to(ref, inplace.data())) << "in place, threads " << threads;
  }
}

TEST(KernelsElementwise, ConcatChannels) {
  const Tensor a = golden("concat_in0"), b = golden("concat_in1"), c = golden("concat_in2");
  const Tensor ref = golden("concat_out");
  Tensor out = nan_tensor(ref.shape());
  concat_channels({as_chw(a), as_chw(b), as_chw(c)}, view(out));
  EXPECT_TRUE(close_to(ref, out.data(), 0.0));
  Tensor wrong({9, 7, 9});
  EXPECT_THROW(concat_channels({as_chw(a), as_chw(b), as_chw(c)}, view(wrong)), std::invalid_argument);
}

TEST(KernelsElementwise, Add) {
  const Tensor a = golden("add_a"), b = golden("add_b"), ref = golden("add_out");
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor(a.shape());
    add(as_chw(a), as_chw(b), view(out), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
    Tensor acc = copy_of(a);
    add(as_chw(acc), as_chw(b), view(acc), threads);
    EXPECT_TRUE(close_to(ref, acc.data())) << "in place, threads " << threads;
  }
}

TEST(KernelsElementwise, L2NormalizeChannels) {
  const Tensor in = golden("l2n_in"), ref = golden("l2n_out");
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor(in.shape());
    l2_normalize_channels(as_chw(in), view(out), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
    Tensor inplace = copy_of(in);
    l2_normalize_channels(as_chw(inplace), view(inplace), threads);
    EXPECT_TRUE(close_to(ref, inplace.data())) << "in place, threads " << threads;
    EXPECT_EQ(out[17], 0.f);  // the all-zero column stays zero, not NaN
  }
}

TEST(KernelsElementwise, SpatialMean) {
  const Tensor in = golden("mean_in"), ref = golden("mean_out");
  std::vector<float> out(size_t(in.dim(0)), std::numeric_limits<float>::quiet_NaN());
  spatial_mean(as_chw(in), out.data());
  EXPECT_TRUE(close_to(ref, out.data()));
}

// Bit for bit the plain interleave loop followed by apply_act(ELU), with and without the add,
// for widths around the packet (whole packets, a tail, shorter than one), with signed zeros.
TEST(KernelsElementwise, InterleaveAddEluRow) {
  std::mt19937 rng(11);
  std::normal_distribution<float> n(0.f, 2.f);
  for (int w : {1, 3, 8, 13, 16, 31, 64, 65}) {
    std::vector<float> q0(w), q1(w), base(2 * w);
    for (float& x : q0) x = n(rng);
    for (float& x : q1) x = n(rng);
    for (float& x : base) x = n(rng);
    q0[0] = -0.f;
    base[1] = 0.f;
    q1[0] = -0.f;  // -0 + +0 and -0 alone: the ELU's + 0 must match apply_act's
    for (bool accumulate : {false, true}) {
      SCOPED_TRACE("w " + std::to_string(w) + (accumulate ? " accumulate" : ""));
      std::vector<float> ref = base, out = base;
      for (int x = 0; x < w; ++x) {
        ref[2 * x] = accumulate ? ref[2 * x] + q0[x] : q0[x];
        ref[2 * x + 1] = accumulate ? ref[2 * x + 1] + q1[x] : q1[x];
      }
      apply_act(Act::ELU, ref.data(), 2 * w, 1);
      interleave_add_elu_row(out.data(), q0.data(), q1.data(), w, accumulate);
      EXPECT_EQ(std::memcmp(ref.data(), out.data(), sizeof(float) * ref.size()), 0);
    }
  }
}

}  // namespace
}  // namespace mmism
