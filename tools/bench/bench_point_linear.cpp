// The set-abstraction MLP layers 2 and 3 (PointLinear) on one cache block of 512 rows, one
// thread, as SetAbstraction::process_block runs them: sa1's 64 -> 64 -> 128 (groups of 64
// rows) and sa2-sa4's 128 -> 128 -> 256 (groups of 32 / 16), dense or skipping zero columns. GFLOP/s against the same-run peak of
// bench_kernels' gemm_1024 tells how close each shape is to the FMA limit.
// Also fp2's and the voting module's layers (run, one thread's half of 1024 rows).
// Run: build/tools/bench/bench_point_linear [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "src/kernels/point_linear.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

constexpr int kRows = 512;  // backbones/pointnet2_sa.cpp kBlockRows

std::vector<float> random_vec(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 0.2f);
  std::vector<float> v(n);
  for (float& x : v) x = nd(rng);
  return v;
}

// args: in, mid, out, group (rows per max-pool group), skip (set_skip_zero_columns on both
// layers, as SetAbstraction sets them), zero_pct (that share of each 8-row tile's input columns
// zero in all 8 rows, as after layer 1's ReLU in a frame: ~30 %; the other values dense).
void BM_SaLayers23(benchmark::State& st) {
  const int in = int(st.range(0)), mid = int(st.range(1)), out = int(st.range(2)), group = int(st.range(3));
  PointLinear l2(in, mid, random_vec(size_t(in) * mid, 1), random_vec(mid, 2), true);
  PointLinear l3(mid, out, random_vec(size_t(mid) * out, 3), random_vec(out, 4), true);
  l2.set_skip_zero_columns(st.range(4) != 0);
  l3.set_skip_zero_columns(st.range(4) != 0);
  std::vector<float> H1 = random_vec(size_t(kRows) * in, 5);
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> pct(0, 99);
  for (int t = 0; t < kRows / 8; ++t)
    for (int k = 0; k < in; ++k)
      if (pct(rng) < st.range(5))
        for (int r = 0; r < 8; ++r) H1[size_t(t * 8 + r) * in + k] = 0.f;
  std::vector<float> H2(size_t(kRows) * l2.out_padded());
  std::vector<float> pooled(size_t(kRows / group) * l3.out_padded());
  std::vector<int32_t> owner(kRows / 8);
  for (int t = 0; t < kRows / 8; ++t) owner[t] = t * 8 / group;
  for (auto _ : st) {
    std::fill(pooled.begin(), pooled.end(), 0.f);
    l2.run(H1.data(), in, kRows, H2.data(), l2.out_padded());
    l3.run_maxpool_tiles(H2.data(), l2.out_padded(), kRows / 8, owner.data(), pooled.data(), l3.out_padded());
    benchmark::DoNotOptimize(pooled.data());
    benchmark::ClobberMemory();
  }
  const double flops = l2.flops(kRows) + l3.flops(kRows);
  st.counters["GFLOP/s"] = benchmark::Counter(flops * double(st.iterations()) * 1e-9, benchmark::Counter::kIsRate);
}

// Plain layers (run) on one thread's share of 1024 rows: fp2 512 -> 256 -> 256, the fusion's
// 416 -> 256 and the voting MLP 256 -> 256 -> 256 -> 259 (docs/model.md §8).
// Args: rows per call (512: one thread's half of the seeds, as the frame runs them); cold: 1 to
// evict the caches before every pass (in the frame, weights and inputs arrive from L3 or DRAM);
// threads: each runs its own rows with the shared weights, as the frame's two threads.
void BM_Mlp(benchmark::State& st, std::vector<int> w) {
  const int rows = int(st.range(0)), threads = int(st.range(2));
  const bool cold = st.range(1) != 0;
  std::vector<PointLinear> layers;
  std::vector<std::vector<float>> act{random_vec(size_t(rows) * threads * w[0], 5)};
  double flops = 0;
  for (size_t i = 0; i + 1 < w.size(); ++i) {
    layers.emplace_back(w[i], w[i + 1], random_vec(size_t(w[i]) * w[i + 1], unsigned(i)),
                        random_vec(w[i + 1], unsigned(i + 7)), i + 2 < w.size());
    act.emplace_back(size_t(rows) * threads * layers.back().out_padded());
    flops += layers.back().flops(rows) * threads;
  }
  std::vector<float> evict(size_t(cold ? 64 : 0) << 20 >> 2);  // 64 MB, beyond L3
  for (auto _ : st) {
    if (cold) {
      st.PauseTiming();
      for (size_t i = 0; i < evict.size(); i += 16) evict[i] += 1.f;
      benchmark::ClobberMemory();
      st.ResumeTiming();
    }
    kern::parallel(threads, [&](int t, int) {
      int64_t ld = w[0];
      for (size_t i = 0; i < layers.size(); ++i) {
        layers[i].run(act[i].data() + t * rows * ld, ld, rows,
                      act[i + 1].data() + t * rows * layers[i].out_padded(), layers[i].out_padded());
        ld = layers[i].out_padded();
      }
    });
    benchmark::DoNotOptimize(act.back().data());
    benchmark::ClobberMemory();
  }
  st.counters["GFLOP/s"] = benchmark::Counter(flops * double(st.iterations()) * 1e-9, benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_Mlp, fp2_512-256-256, std::vector<int>{512, 256, 256})
    ->ArgsProduct({{512, 128}, {0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Mlp, fusion_416-256, std::vector<int>{416, 256})
    ->ArgsProduct({{512, 128}, {0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Mlp, sa_128-128-256, std::vector<int>{128, 128, 256})
    ->ArgsProduct({{512, 128}, {0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Mlp, vote_256-256-256-259, std::vector<int>{256, 256, 256, 259})
    ->ArgsProduct({{512, 128}, {0, 1}, {1, 2}})->UseRealTime()->Unit(benchmark::kMicrosecond);

BENCHMARK(BM_SaLayers23)->ArgNames({"in", "mid", "out", "group", "skip", "zero_pct"})
    ->ArgsProduct({{64}, {64}, {128}, {64}, {0, 1}, {0, 30}})
    ->ArgsProduct({{128}, {128}, {256}, {32, 16}, {0, 1}, {0, 30}})
    ->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mmism

BENCHMARK_MAIN();
