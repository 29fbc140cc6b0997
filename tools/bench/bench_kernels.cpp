// Kernel benchmarks: the conv shapes of RegNetX-400MF at 192x256, the VoteNet SA1 shared MLP,
// and an Eigen GEMM 1024^3 as the peak to compare against, each with 1 and 2 threads.
// Run: build-*/tools/bench/bench_kernels [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/gemm.h"
#include "src/runtime/tensor.h"

namespace mmism {
namespace {

void set_rate(benchmark::State& st, double flops) {
  st.counters["GFLOP/s"] = benchmark::Counter(flops * double(st.iterations()) * 1e-9,
                                              benchmark::Counter::kIsRate);
  st.counters["MFLOP"] = flops * 1e-6;
}

std::vector<float> random_vec(size_t n, float scale, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, scale);
  std::vector<float> v(n);
  for (float& x : v) x = nd(rng);
  return v;
}

BatchNormParams random_bn(int c, unsigned seed) {
  BatchNormParams bn;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.5f, 1.5f);
  for (int i = 0; i < c; ++i) {
    bn.gamma.push_back(u(rng));
    bn.beta.push_back(u(rng) - 1.f);
    bn.mean.push_back(u(rng) - 1.f);
    bn.var.push_back(u(rng));
  }
  return bn;
}

struct ConvShape {
  std::string name;
  int in_c, out_c, k, stride, groups, h, w;
  Act act;
  PadMode pad_mode = PadMode::Zero;
};

void BM_Conv(benchmark::State& st, ConvShape c) {
  const int threads = int(st.range(0));
  Conv2d::Spec s;
  s.in_c = c.in_c;
  s.out_c = c.out_c;
  s.kh = s.kw = c.k;
  s.stride = c.stride;
  s.pad = c.k / 2;
  s.groups = c.groups;
  s.act = c.act;
  s.pad_mode = c.pad_mode;
  const int fan_in = c.in_c / c.groups * c.k * c.k;
  const BatchNormParams bn = random_bn(c.out_c, 3);
  const Conv2d conv(s, random_vec(size_t(c.out_c) * fan_in, 0.1f, 1), {}, &bn);
  Tensor in({c.in_c, c.h, c.w});
  const std::vector<float> x = random_vec(size_t(in.numel()), 1.f, 2);
  std::copy(x.begin(), x.end(), in.data());
  Tensor out({c.out_c, conv.out_h(c.h), conv.out_w(c.w)});
  out.fill(0.f);
  std::vector<float> scratch(conv.scratch_floats(c.h, c.w) + 1, 0.f);
  for (auto _ : st) {
    conv.run(as_chw(in), as_chw(out), scratch.data(), threads);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_rate(st, conv.flops(c.h, c.w));
}

// The same conv through one kernel chosen by hand (blocked direct vs im2col + Eigen GEMM), to
// check the path heuristic in conv2d_impl.cpp on the heavy dense shapes.
void BM_ConvKernel(benchmark::State& st, ConvShape c, int kernel) {
  // kernel 0: blocked pixel tiles, 1: blocked channel tiles, 2: im2col + Eigen, 3: blocked row tiles
  const bool blocked = kernel != 2;
  const int threads = int(st.range(0));
  Conv2d::Spec s;
  s.in_c = c.in_c;
  s.out_c = c.out_c;
  s.kh = s.kw = c.k;
  s.stride = c.stride;
  s.pad = c.k / 2;
  s.groups = c.groups;
  s.act = c.act;
  s.pad_mode = c.pad_mode;
  const int fan_in = c.in_c / c.groups * c.k * c.k;
  const std::vector<float> w = random_vec(size_t(c.out_c) * fan_in, 0.1f, 1), b(size_t(c.out_c), 0.1f);
  const std::vector<float> packed = blocked ? conv_impl::pack_blocked_weight(s, w) : w;
  const Conv2d ref(s, w, b);
  const int oh = ref.out_h(c.h), ow = ref.out_w(c.w);
  Tensor in({c.in_c, c.h, c.w});
  const std::vector<float> x = random_vec(size_t(in.numel()), 1.f, 2);
  std::copy(x.begin(), x.end(), in.data());
  Tensor out({c.out_c, oh, ow});
  out.fill(0.f);
  std::vector<float> scratch((blocked ? conv_impl::blocked_scratch_floats(s, c.h, c.w, oh, ow)
                                      : conv_impl::im2col_scratch_floats(s, oh, ow)) + 1, 0.f);
  for (auto _ : st) {
    if (blocked)
      conv_impl::blocked_conv(s, packed.data(), b.data(), as_chw(in), as_chw(out), scratch.data(), threads,
                              kernel == 1   ? conv_impl::BlockedScheme::ChannelTiles
                              : kernel == 3 ? conv_impl::BlockedScheme::RowTiles
                                            : conv_impl::BlockedScheme::PixelTiles);
    else
      conv_impl::im2col_gemm_conv(s, packed.data(), b.data(), as_chw(in), as_chw(out), scratch.data(), threads);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  set_rate(st, ref.flops(c.h, c.w));
}

// VoteNet SA1: 2048 centroids x 64 neighbours as one 7 x 1 x 131072 map, 7 -> 64 -> 64 -> 128,
// each Conv + BN + ReLU (BN folded, ReLU fused).
void BM_SA1SharedMlp(benchmark::State& st) {
  const int threads = int(st.range(0));
  const int n = 2048 * 64;
  const int widths[] = {7, 64, 64, 128};
  std::vector<Conv2d> layers;
  double flops = 0;
  for (int i = 0; i < 3; ++i) {
    Conv2d::Spec s;
    s.in_c = widths[i];
    s.out_c = widths[i + 1];
    s.act = Act::ReLU;
    const BatchNormParams bn = random_bn(s.out_c, 10 + i);
    layers.emplace_back(s, random_vec(size_t(s.in_c) * s.out_c, 0.2f, i), std::vector<float>{}, &bn);
    flops += layers.back().flops(1, n);
  }
  std::vector<Tensor> act;
  for (int c : widths) {
    act.emplace_back(Shape{c, 1, n});
    act.back().fill(0.f);
  }
  const std::vector<float> x = random_vec(size_t(act[0].numel()), 1.f, 5);
  std::copy(x.begin(), x.end(), act[0].data());
  for (auto _ : st) {
    for (int i = 0; i < 3; ++i) layers[i].run(as_chw(act[i]), as_chw(act[i + 1]), nullptr, threads);
    benchmark::DoNotOptimize(act[3].data());
    benchmark::ClobberMemory();
  }
  set_rate(st, flops);
}

void BM_Gemm1024(benchmark::State& st) {
  const int threads = int(st.range(0));
  const int n = 1024;
  const std::vector<float> A = random_vec(size_t(n) * n, 1.f, 1), B = random_vec(size_t(n) * n, 1.f, 2);
  std::vector<float> C(size_t(n) * n, 0.f);
  for (auto _ : st) {
    gemm(n, n, n, A.data(), n, B.data(), n, C.data(), n, false, threads);
    benchmark::DoNotOptimize(C.data());
    benchmark::ClobberMemory();
  }
  set_rate(st, 2.0 * n * n * n);
}

// RegNetX-400MF (torchvision 0.14) at 192x256: stem, then per stage the first block's 1x1 a,
// grouped 3x3 b (stride 2), the projection, a later block's b (stride 1) and the 1x1 c.
std::vector<ConvShape> regnet_shapes() {
  std::vector<ConvShape> v;
  v.push_back({"stem_3x3s2_3-32", 3, 32, 3, 2, 1, 192, 256, Act::ReLU});
  const int widths[] = {32, 64, 160, 400}, depths[] = {1, 2, 7, 12};
  int w_in = 32, h = 96, w = 128;
  for (int i = 0; i < 4; ++i) {
    const int wo = widths[i], g = wo / 16;
    const std::string st = "s" + std::to_string(i + 1) + "_";
    v.push_back({st + "a_1x1_" + std::to_string(w_in) + "-" + std::to_string(wo), w_in, wo, 1, 1, 1, h, w, Act::ReLU});
    v.push_back({st + "b_3x3s2_g" + std::to_string(g), wo, wo, 3, 2, g, h, w, Act::ReLU});
    v.push_back({st + "proj_1x1s2_" + std::to_string(w_in) + "-" + std::to_string(wo), w_in, wo, 1, 2, 1, h, w, Act::None});
    h /= 2;
    w /= 2;
    if (depths[i] > 1) {
      v.push_back({st + "a_1x1_" + std::to_string(wo) + "-" + std::to_string(wo), wo, wo, 1, 1, 1, h, w, Act::ReLU});
      v.push_back({st + "b_3x3s1_g" + std::to_string(g), wo, wo, 3, 1, g, h, w, Act::ReLU});
    }
    v.push_back({st + "c_1x1_" + std::to_string(wo) + "-" + std::to_string(wo), wo, wo, 1, 1, 1, h, w, Act::None});
    w_in = wo;
  }
  return v;
}

// Other heavy convs of the frame (docs/model.md §4-7), for comparison with the RegNet ones.
std::vector<ConvShape> other_shapes() {
  return {
      {"depth_upconv0_1_16-16_192x256", 16, 16, 3, 1, 1, 192, 256, Act::ELU, PadMode::Reflect},
      {"depth_upconv1_1_64-32_96x128", 64, 32, 3, 1, 1, 96, 128, Act::ELU, PadMode::Reflect},
      {"depth_upconv2_1_112-64_48x64", 112, 64, 3, 1, 1, 48, 64, Act::ELU, PadMode::Reflect},
      {"depth_upconv4_1_480-256_12x16", 480, 256, 3, 1, 1, 12, 16, Act::ELU, PadMode::Reflect},
      {"seg_conv_64-64_48x64", 64, 64, 3, 1, 1, 48, 64, Act::ReLU},
      {"pose_heads_fused_64-384_48x64", 64, 384, 3, 1, 1, 48, 64, Act::ReLU},
      {"bifpn_dw_64_48x64", 64, 64, 3, 1, 64, 48, 64, Act::None},
      {"depth_disp0_16-1_192x256", 16, 1, 3, 1, 1, 192, 256, Act::Sigmoid, PadMode::Reflect},
  };
}

// Dense 3x3 shapes spanning the reduction length K = in_c * 9 (path heuristic check).
std::vector<ConvShape> dense_shapes() {
  return {
      {"K144_16-16_192x256", 16, 16, 3, 1, 1, 192, 256, Act::ELU, PadMode::Reflect},
      {"K576_64-64_48x64", 64, 64, 3, 1, 1, 48, 64, Act::ReLU},
      {"K576_64-384_48x64", 64, 384, 3, 1, 1, 48, 64, Act::ReLU},
      {"K1008_112-64_48x64", 112, 64, 3, 1, 1, 48, 64, Act::ELU, PadMode::Reflect},
      {"K1152_128-64_24x32", 128, 64, 3, 1, 1, 24, 32, Act::ELU, PadMode::Reflect},
      {"K2016_224-128_24x32", 224, 128, 3, 1, 1, 24, 32, Act::ELU, PadMode::Reflect},
      {"K2304_256-256_6x8", 256, 256, 3, 1, 1, 6, 8, Act::ReLU},
      // one packet wide with AVX-512: the depth head's upconv3_0 and level-3 skip conv
      {"K2304_256-128_12x16", 256, 128, 3, 1, 1, 12, 16, Act::ELU, PadMode::Reflect},
      {"K2016_224-256_12x16", 224, 256, 3, 1, 1, 12, 16, Act::ELU, PadMode::Reflect},
      {"K288_32-64s2_96x128", 32, 64, 3, 2, 1, 96, 128, Act::ReLU},
      {"K27_3-32s2_192x256_stem", 3, 32, 3, 2, 1, 192, 256, Act::ReLU},
  };
}

// 1 and 2 threads, wall-clock time in ms. With --benchmark_repetitions=N the "min" row gives the
// best time (and "max" the best GFLOP/s): on a shared, noisy machine these are the fair ones.
benchmark::internal::Benchmark* configure(benchmark::internal::Benchmark* b) {
  return b->UseRealTime()
      ->Unit(benchmark::kMillisecond)
      ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
      ->ComputeStatistics("max", [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); });
}

int register_all() {
  configure(benchmark::RegisterBenchmark("gemm_1024", BM_Gemm1024)->ArgName("threads")->Arg(1)->Arg(2));
  for (const ConvShape& c : regnet_shapes())
    configure(benchmark::RegisterBenchmark(("regnet/" + c.name).c_str(), BM_Conv, c)->ArgName("threads")->Arg(1)->Arg(2));
  for (const ConvShape& c : other_shapes())
    configure(benchmark::RegisterBenchmark(("other/" + c.name).c_str(), BM_Conv, c)->ArgName("threads")->Arg(1)->Arg(2));
  const char* kernel_names[] = {"/pixel_tiles", "/channel_tiles", "/im2col_eigen", "/row_tiles"};
  for (const ConvShape& c : dense_shapes())
    for (int k : {0, 1, 2, 3})
      configure(benchmark::RegisterBenchmark(("dense_kernel/" + c.name + kernel_names[k]).c_str(),
                                             BM_ConvKernel, c, k)->ArgName("threads")->Arg(1)->Arg(2));
  for (const ConvShape& c : regnet_shapes())
    if (c.groups > 1)
      for (int k : {0, 1})
        configure(benchmark::RegisterBenchmark(("grouped_kernel/" + c.name + kernel_names[k]).c_str(),
                                               BM_ConvKernel, c, k)->ArgName("threads")->Arg(1)->Arg(2));
  configure(benchmark::RegisterBenchmark("votenet_sa1_mlp_7-64-64-128", BM_SA1SharedMlp)->ArgName("threads")->Arg(1)->Arg(2));
  return 0;
}
const int registered = register_all();

}  // namespace
}  // namespace mmism

BENCHMARK_MAIN();
