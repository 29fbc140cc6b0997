// Speed of the 2D network at 192x256 (Google Benchmark; never a test).
//
//   bench_net2d [--benchmark_filter=...]            weights: $MMISM_WEIGHTS, else the net2d
//                                                   test golden file in this build tree
//   BM_Net2D/threads        all 2D tasks (depth, seg, pose, ego), per-stage ms and GFLOP/s as
//                           counters (mean per iteration)
//   BM_RegNetTrunk/threads  the RGB trunk alone (compare with tools/bench/ort/bench_ort.js)
//   BM_RegNetStages/threads the trunk per stage (compare with tools/bench/ort/profile_ort.js)
//   BM_Conv/<layer>/threads every distinct conv shape of the 2D network, alone, with GFLOP/s —
//                           the numbers to hand to the kernels' owner
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "backbones/regnet.h"
#include "heads/pose_decode.h"
#include "heads/seg_head.h"
#include "src/kernels/conv2d.h"
#include "src/model/network2d.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace {

std::string weights_path() {
  if (const char* p = std::getenv("MMISM_WEIGHTS")) return p;
#ifdef MMISM_BINARY_DIR
  return std::string(MMISM_BINARY_DIR) + "/golden/net2d/net2d_f32.safetensors";
#else
  return "net2d_f32.safetensors";
#endif
}

struct Fixture {
  WeightsFile w;
  Config cfg;
  std::unique_ptr<Network2D> net;
  Tensor rgb{1, 3, 192, 256}, sparse{1, 2, 48, 64};
  Fixture() : w(WeightsFile::open(weights_path())), cfg(parse_config(w.config_json(), w.source())) {
    net = std::make_unique<Network2D>(w, cfg);
    std::mt19937 rng(1);
    std::normal_distribution<float> n(0.f, 1.f);
    for (int64_t i = 0; i < rgb.numel(); ++i) rgb[i] = n(rng);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    for (int i = 0; i < 48 * 64; ++i) {
      const bool valid = u(rng) < 0.7f;
      sparse[i] = valid ? 0.5f + 4.f * u(rng) : 0.f;
      sparse[48 * 64 + i] = valid ? 1.f : 0.f;
    }
  }
  static Fixture& get() {
    static Fixture f;
    return f;
  }
};

void BM_Net2D(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  auto state = f.net->make_state();
  Net2DRequest req;
  req.depth = req.seg = req.pose = req.ego = true;
  std::vector<StageTime> times;
  times.reserve(64);
  f.net->run(as_chw(f.rgb), as_chw(f.sparse), req, *state, threads, &times);  // warm-up
  std::map<std::string, double> ms, gflop;
  double total_gflop = 0;
  for (auto _ : st) {
    times.clear();
    f.net->run(as_chw(f.rgb), as_chw(f.sparse), req, *state, threads, &times);
    for (const StageTime& t : times) {
      ms[t.name] += t.ms;
      gflop[t.name] = t.gflop;
    }
  }
  const double n = double(st.iterations());
  for (auto& [name, v] : ms) {
    st.counters[name + "_ms"] = v / n;
    if (gflop[name] > 0) st.counters[name + "_GFLOPs"] = gflop[name] / (v / n * 1e-3);
    total_gflop += gflop[name];
  }
  st.counters["GFLOP"] = total_gflop;
  st.counters["GFLOPs"] = benchmark::Counter(total_gflop * 1e9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Net2D)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The RGB trunk alone with its outputs and planned work.
struct TrunkRun {
  RegNetX400MF net;
  RegNetX400MF::Work work;
  std::vector<float> scratch;
  std::array<Tensor, 5> c;
  std::array<CHW, 5> v;
  explicit TrunkRun(const WeightsFile& w) : net(w, "backbone_rgb.", 192, 256) {
    net.plan(work);
    scratch.assign(net.scratch_floats() + 1, 0.f);
    for (int l = 1; l <= 5; ++l) {
      c[l - 1].resize({1, net.channels(l), net.height(l), net.width(l)});
      c[l - 1].fill(0.f);
      v[l - 1] = as_chw(c[l - 1]);
    }
  }
  void run(ConstCHW rgb, int threads, std::vector<StageTime>* times = nullptr) {
    net.run(rgb, v, work, scratch.data(), threads, times);
  }
};

void BM_RegNetTrunk(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  TrunkRun trunk(f.w);
  for (int i = 0; i < 20; ++i) trunk.run(as_chw(f.rgb), threads);  // warm-up
  // Per-run median and minimum, as tools/bench/ort/bench_ort.js reports them for ONNX Runtime.
  std::vector<double> ms;
  ms.reserve(1 << 16);
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    trunk.run(as_chw(f.rgb), threads);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  st.counters["median_ms"] = ms[ms.size() / 2];
  st.counters["min_ms"] = ms.front();
  st.counters["GFLOPs"] = benchmark::Counter(trunk.net.gflop() * 1e9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RegNetTrunk)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The trunk per stage (stem, stage1 .. stage4): mean ms per run, the numbers to set beside
// tools/bench/ort/profile_ort.js.
void BM_RegNetStages(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  TrunkRun trunk(f.w);
  for (int i = 0; i < 20; ++i) trunk.run(as_chw(f.rgb), threads);  // warm-up
  std::vector<StageTime> times;
  times.reserve(8);
  std::map<std::string, double> ms;
  for (auto _ : st) {
    times.clear();
    trunk.run(as_chw(f.rgb), threads, &times);
    for (const StageTime& t : times) ms[t.name] += t.ms;
  }
  for (auto& [name, v] : ms) st.counters[name + "_ms"] = v / double(st.iterations());
}
BENCHMARK(BM_RegNetStages)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// The parts that are not convolutions: CenterNet decoding and the fused upsample + argmax labels.
void BM_PoseDecode(benchmark::State& st) {
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0.f, 1.f);
  auto map = [&](int c, float mean, float sd) {
    Tensor t({1, c, 48, 64});
    for (int64_t i = 0; i < t.numel(); ++i) t[i] = mean + sd * n(rng);
    return t;
  };
  Tensor hm = map(1, -4, 2), wh = map(2, 6, 1), reg = map(2, 0.5f, 0.1f), hps = map(34, 0, 3),
         hm_hp = map(17, -4, 2), off = map(2, 0.5f, 0.1f);
  PoseDecoder dec(48, 64, PoseDecodeParams{});
  PoseDecoder::Work work;
  dec.plan(work);
  std::vector<PoseDetection> out(dec.k());
  std::vector<float> det(dec.k() * 40), js(dec.k() * 17);
  auto v = [](const Tensor& t) { return as_chw(t); };
  PoseHeadMaps maps{v(hm), v(wh), v(reg), v(hps), v(hm_hp), v(off)};
  for (auto _ : st) dec.decode(maps, work, out.data(), det.data(), js.data());
}
BENCHMARK(BM_PoseDecode)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(0.5);

void BM_SegLabels(benchmark::State& st) {
  Fixture& f = Fixture::get();
  SegHead head(f.w, "head_seg.", 48, 64, 192, 256, 150);
  SegHead::Work work;
  head.plan(work);
  // The network's own logits (spatially smooth, as real ones): i.i.d. noise would be unlike
  // anything the head produces.
  auto state = f.net->make_state();
  Net2DRequest req;
  req.seg = true;
  f.net->run(as_chw(f.rgb), as_chw(f.sparse), req, *state, 1, nullptr);
  const Tensor logits = *Network2D::stage(*state, "head_seg.logits");
  std::vector<uint8_t> labels(192 * 256);
  for (auto _ : st) head.labels_from_logits(as_chw(logits), work, labels.data(), int(st.range(0)));
}
BENCHMARK(BM_SegLabels)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(0.5);

// Distinct conv shapes of the 2D network at 192x256: name, spec, input size, uses per frame.
struct ConvCase {
  const char* name;
  int in_c, out_c, k, stride, groups, h, w, uses;
  PadMode pad = PadMode::Zero;
};
const std::vector<ConvCase>& conv_cases() {
  static const std::vector<ConvCase> v = {
      // RegNetX-400MF trunk (f.c of a projection block = [f.c | proj] stacked 1x1)
      {"stem_3x3s2_3-32", 3, 32, 3, 2, 1, 192, 256, 1},
      {"b1_a_1x1_32-32@96x128", 32, 32, 1, 1, 1, 96, 128, 1},
      {"b1_b_3x3s2g2_32@96x128", 32, 32, 3, 2, 2, 96, 128, 1},
      {"b1_c+proj_1x1_64-32@48x64", 64, 32, 1, 1, 1, 48, 64, 1},
      {"b2_a_1x1_32-64@48x64", 32, 64, 1, 1, 1, 48, 64, 1},
      {"b2_b_3x3s2g4_64@48x64", 64, 64, 3, 2, 4, 48, 64, 1},
      {"b2_c+proj_1x1_96-64@24x32", 96, 64, 1, 1, 1, 24, 32, 1},
      {"b2_a_1x1_64-64@24x32", 64, 64, 1, 1, 1, 24, 32, 2},  // block2-1 a and c
      {"b2_b_3x3g4_64@24x32", 64, 64, 3, 1, 4, 24, 32, 1},
      {"b3_a_1x1_64-160@24x32", 64, 160, 1, 1, 1, 24, 32, 1},
      {"b3_b_3x3s2g10_160@24x32", 160, 160, 3, 2, 10, 24, 32, 1},
      {"b3_c+proj_1x1_224-160@12x16", 224, 160, 1, 1, 1, 12, 16, 1},
      {"b3_1x1_160-160@12x16", 160, 160, 1, 1, 1, 12, 16, 12},  // 6 blocks x (a, c)
      {"b3_b_3x3g10_160@12x16", 160, 160, 3, 1, 10, 12, 16, 6},
      {"b4_a_1x1_160-400@12x16", 160, 400, 1, 1, 1, 12, 16, 1},
      {"b4_b_3x3s2g25_400@12x16", 400, 400, 3, 2, 25, 12, 16, 1},
      {"b4_c+proj_1x1_560-400@6x8", 560, 400, 1, 1, 1, 6, 8, 1},
      {"b4_1x1_400-400@6x8", 400, 400, 1, 1, 1, 6, 8, 22},  // 11 blocks x (a, c)
      {"b4_b_3x3g25_400@6x8", 400, 400, 3, 1, 25, 6, 8, 11},
      // heads
      {"pose_fused_3x3_64-384@48x64", 64, 384, 3, 1, 1, 48, 64, 1},
      {"seg_3x3_64-64@48x64", 64, 64, 3, 1, 1, 48, 64, 2},
      {"bifpn_dw3x3_64@48x64", 64, 64, 3, 1, 64, 48, 64, 3},
      // depth head (phase form): upconv{i}_0, the 2x2 phase conv on the padded x0, the skip conv
      {"depth_up4_0_3x3r_528-256@6x8", 528, 256, 3, 1, 1, 6, 8, 1, PadMode::Reflect},
      {"depth_up3_0_3x3r_256-128@12x16", 256, 128, 3, 1, 1, 12, 16, 1, PadMode::Reflect},
      {"depth_up2_0_3x3r_128-64@24x32", 128, 64, 3, 1, 1, 24, 32, 1, PadMode::Reflect},
      {"depth_up1_0_3x3r_64-32@48x64", 64, 32, 3, 1, 1, 48, 64, 1, PadMode::Reflect},
      {"depth_up0_0_3x3r_32-16@96x128", 32, 16, 3, 1, 1, 96, 128, 1, PadMode::Reflect},
      // levels 4..2 run the phases split (one conv per phase on a (h+1) x (w+1) window);
      // the joint form of those levels is kept for comparison (uses 0)
      {"depth_ph4_2x2_256-1024@8x10", 256, 1024, 2, 1, 1, 8, 10, 0},
      {"depth_ph3_2x2_128-512@14x18", 128, 512, 2, 1, 1, 14, 18, 0},
      {"depth_ph2_2x2_64-256@26x34", 64, 256, 2, 1, 1, 26, 34, 0},
      {"depth_ph4split_2x2_256-256@7x9", 256, 256, 2, 1, 1, 7, 9, 4},
      {"depth_ph3split_2x2_128-128@13x17", 128, 128, 2, 1, 1, 13, 17, 4},
      {"depth_ph2split_2x2_64-64@25x33", 64, 64, 2, 1, 1, 25, 33, 4},
      {"depth_ph1_2x2_32-128@50x66", 32, 128, 2, 1, 1, 50, 66, 1},
      {"depth_ph0_2x2_16-64@98x130", 16, 64, 2, 1, 1, 98, 130, 1},
      {"depth_sk4_3x3r_224-256@12x16", 224, 256, 3, 1, 1, 12, 16, 1, PadMode::Reflect},
      {"depth_sk3_3x3r_96-128@24x32", 96, 128, 3, 1, 1, 24, 32, 1, PadMode::Reflect},
      {"depth_sk2_3x3r_48-64@48x64", 48, 64, 3, 1, 1, 48, 64, 1, PadMode::Reflect},
      {"depth_sk1_3x3r_32-32@96x128", 32, 32, 3, 1, 1, 96, 128, 1, PadMode::Reflect},
      {"depth_plain4_3x3r_480-256@12x16", 480, 256, 3, 1, 1, 12, 16, 0, PadMode::Reflect},
      {"depth_plain3_3x3r_224-128@24x32", 224, 128, 3, 1, 1, 24, 32, 0, PadMode::Reflect},
      {"depth_disp0_3x3r_16-1@192x256", 16, 1, 3, 1, 1, 192, 256, 1, PadMode::Reflect},
      {"ego_squeeze_1x1_528-256@6x8", 528, 256, 1, 1, 1, 6, 8, 1},
      {"ego_pose0_3x3_512-256@6x8", 512, 256, 3, 1, 1, 6, 8, 1},
      {"ego_pose1_3x3_256-256@6x8", 256, 256, 3, 1, 1, 6, 8, 1},
      {"ego_pose2_1x1_256-6@6x8", 256, 6, 1, 1, 1, 6, 8, 1},
      {"seg_cls_1x1_64-150@48x64", 64, 150, 1, 1, 1, 48, 64, 1},
      {"pose_1x1_64-34@48x64", 64, 34, 1, 1, 1, 48, 64, 1},
      {"lateral_1x1_400-64@6x8", 400, 64, 1, 1, 1, 6, 8, 1},
  };
  return v;
}

void BM_Conv(benchmark::State& st) {
  const ConvCase& c = conv_cases()[size_t(st.range(0))];
  const int threads = int(st.range(1));
  Conv2d::Spec s;
  s.in_c = c.in_c;
  s.out_c = c.out_c;
  s.kh = s.kw = c.k;
  s.stride = c.stride;
  s.pad = c.k == 2 ? 0 : c.k / 2;
  s.groups = c.groups;
  s.pad_mode = c.pad;
  s.act = Act::ReLU;
  std::mt19937 rng(2);
  std::normal_distribution<float> n(0.f, 0.1f);
  std::vector<float> wt(size_t(c.out_c) * (c.in_c / c.groups) * c.k * c.k), b(c.out_c);
  for (float& x : wt) x = n(rng);
  for (float& x : b) x = n(rng);
  Conv2d conv(s, wt, b);
  Tensor in({1, c.in_c, c.h, c.w}), out({1, c.out_c, conv.out_h(c.h), conv.out_w(c.w)});
  for (int64_t i = 0; i < in.numel(); ++i) in[i] = n(rng);
  std::vector<float> scratch(conv.scratch_floats(c.h, c.w) + 1, 0.f);
  conv.run(as_chw(in), as_chw(out), scratch.data(), threads);
  for (auto _ : st) conv.run(as_chw(in), as_chw(out), scratch.data(), threads);
  st.SetLabel(c.name);
  st.counters["GFLOPs"] = benchmark::Counter(conv.flops(c.h, c.w), benchmark::Counter::kIsIterationInvariantRate);
  st.counters["uses"] = c.uses;
}
void conv_args(benchmark::internal::Benchmark* b) {
  for (int i = 0; i < int(conv_cases().size()); ++i)
    for (int t : {1, 2}) b->Args({i, t});
}
BENCHMARK(BM_Conv)->Apply(conv_args)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(0.2);

}  // namespace
}  // namespace mmism

BENCHMARK_MAIN();
