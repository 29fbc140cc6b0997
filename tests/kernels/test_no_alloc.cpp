// Kernel run() calls allocate nothing once warmed up (COMMON.md: hot paths allocate nothing):
// every Conv2d path, the GEMM and the element-wise / sampling kernels, with 1 and 2 threads,
// second call. Allocations are counted on every thread by tests/common/alloc_counter.
#include <gtest/gtest.h>

#include <cstddef>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "src/kernels/activation.h"
#include "src/kernels/conv2d.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/elementwise.h"
#include "src/kernels/gemm.h"
#include "src/kernels/pool.h"
#include "src/kernels/resize.h"
#include "src/runtime/tensor.h"
#include "tests/common/alloc_counter.h"

namespace mmism {
namespace {

std::vector<float> random_vec(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 0.3f);
  std::vector<float> v(n);
  for (float& x : v) x = nd(rng);
  return v;
}

CHW chw(float* data, int c, int h, int w) { return CHW{data, c, h, w}; }

// Calls f twice (warm-up: thread pool, per-thread buffers), counts allocations in a third call.
long allocs_in_second_call(const std::function<void()>& f) {
  f();
  f();
  test::alloc_count_start();
  f();
  return test::alloc_count_stop();
}

struct ConvCase {
  std::string name;
  Conv2d::Spec spec;
  int h, w;
};

Conv2d::Spec spec(int in_c, int out_c, int k, int stride, int groups, PadMode pm = PadMode::Zero,
                  Act act = Act::ReLU) {
  Conv2d::Spec s = conv_spec(in_c, out_c, k, act, stride, groups);
  s.pad_mode = pm;
  return s;
}

// Small and large variants of every path (large ones get split over threads).
std::vector<ConvCase> conv_cases() {
  return {
      {"pointwise_small", spec(16, 24, 1, 1, 1), 6, 8},
      {"pointwise_large", spec(64, 128, 1, 1, 1), 48, 64},
      {"pointwise_few_columns", spec(400, 400, 1, 1, 1), 6, 8},
      {"pointwise_strided", spec(64, 128, 1, 2, 1), 48, 64},
      {"depthwise", spec(64, 64, 3, 1, 64), 48, 64},
      {"depthwise_s2", spec(32, 32, 3, 2, 32), 24, 32},
      {"blocked_pixel_tiles", spec(64, 64, 3, 1, 1), 48, 64},
      {"blocked_channel_tiles", spec(400, 400, 3, 1, 25), 6, 8},
      {"blocked_grouped_s2", spec(160, 160, 3, 2, 10), 24, 32},
      {"blocked_stem", spec(3, 32, 3, 2, 1), 96, 128},
      {"blocked_reflect_out1", spec(16, 1, 3, 1, 1, PadMode::Reflect, Act::Sigmoid), 96, 128},
      {"blocked_big_k", spec(512, 256, 3, 1, 1), 6, 8},
      {"im2col_stride3", spec(32, 64, 3, 3, 1, PadMode::Reflect), 48, 64},
      {"im2col_stride4_large", spec(64, 64, 5, 4, 1), 96, 128},
      {"tiny", spec(4, 5, 3, 1, 1), 3, 4},
  };
}

TEST(KernelsNoAlloc, Conv2dEveryPath) {
  std::set<conv_impl::Path> paths;
  for (const ConvCase& c : conv_cases()) {
    SCOPED_TRACE(c.name);
    const Conv2d::Spec& s = c.spec;
    paths.insert(conv_impl::choose_path(s));
    const Conv2d conv(s, random_vec(size_t(s.out_c) * (s.in_c / s.groups) * s.kh * s.kw, 1),
                      random_vec(size_t(s.out_c), 2));
    const std::vector<float> in = random_vec(size_t(s.in_c) * c.h * c.w, 3);
    std::vector<float> out(size_t(s.out_c) * conv.out_h(c.h) * conv.out_w(c.w));
    std::vector<float> scratch(conv.scratch_floats(c.h, c.w) + 1);
    for (int threads : {1, 2}) {
      const long n = allocs_in_second_call([&] {
        conv.run(ConstCHW(in.data(), s.in_c, c.h, c.w), chw(out.data(), s.out_c, conv.out_h(c.h), conv.out_w(c.w)),
                 scratch.data(), threads);
      });
      EXPECT_EQ(n, 0) << "threads " << threads;
    }
  }
  for (conv_impl::Path p : {conv_impl::Path::Pointwise, conv_impl::Path::Depthwise,
                            conv_impl::Path::Blocked, conv_impl::Path::Im2col})
    EXPECT_TRUE(paths.count(p)) << "no case takes path " << int(p);
}

TEST(KernelsNoAlloc, Gemm) {
  for (int n : {64, 300, 700}) {  // 700^2 floats of packing: past Eigen's stack-allocation limit
    const std::vector<float> A = random_vec(size_t(n) * n, 1), B = random_vec(size_t(n) * n, 2);
    std::vector<float> C(size_t(n) * n);
    for (int threads : {1, 2}) {
      const long k = allocs_in_second_call(
          [&] { gemm(n, n, n, A.data(), n, B.data(), n, C.data(), n, false, threads); });
      EXPECT_EQ(k, 0) << "n " << n << ", threads " << threads;
    }
  }
}

TEST(KernelsNoAlloc, ElementwiseAndSampling) {
  const int C = 64, H = 48, W = 64;
  const std::vector<float> a = random_vec(size_t(C) * H * W, 1), b = random_vec(size_t(C) * H * W, 2);
  std::vector<float> out(size_t(C) * H * W * 4);
  const ConstCHW av(a.data(), C, H, W), bv(b.data(), C, H, W);
  BatchNormParams bn;
  bn.gamma.assign(C, 1.1f);
  bn.beta.assign(C, 0.1f);
  bn.mean.assign(C, 0.2f);
  bn.var.assign(C, 0.9f);
  for (int threads : {1, 2}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    EXPECT_EQ(allocs_in_second_call([&] { add(av, bv, chw(out.data(), C, H, W), threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { batchnorm(bn, av, chw(out.data(), C, H, W), threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { softmax_channels(av, chw(out.data(), C, H, W), threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { l2_normalize_channels(av, chw(out.data(), C, H, W), threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { apply_act(Act::ELU, out.data(), int64_t(C) * H * W, threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { max_pool2d(av, chw(out.data(), C, H / 2, W / 2), 3, 2, 1, threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { resize_bilinear(av, chw(out.data(), C, 2 * H, 2 * W), false, threads); }), 0);
    EXPECT_EQ(allocs_in_second_call([&] { resize_nearest(av, chw(out.data(), C, 2 * H, 2 * W), threads); }), 0);
  }
  // The counter works: a fresh allocation is seen.
  test::alloc_count_start();
  std::vector<float>* v = new std::vector<float>(10);
  const long seen = test::alloc_count_stop();
  delete v;
  EXPECT_GE(seen, 2);
}

}  // namespace
}  // namespace mmism
