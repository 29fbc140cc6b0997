// Speed of the 3D branch at 20000 points (Google Benchmark; never a test).
//
//   bench_net3d [--benchmark_filter=...]
//     weights + frame: $MMISM_NET3D_GOLDEN (a case dir of tests/net3d/make_goldens.py), else
//     <build>/golden/net3d_golden/room (run `ctest -R golden_net3d_golden` once)
//   BM_Det3D/threads        the whole branch from depth (sampling .. NMS), per-stage ms and
//                           GFLOP/s as counters (mean per iteration); a table is printed at the end
//   BM_Fps/threads          FPS 2048 of 20000, plain SIMD scan (1 thread, or 2 with a barrier per point)
//   BM_FpsGrid              the same with the cell grid the SA layers use
//   BM_BallQuery/threads    sa1 ball query (grid build + 2048 x 64 query)
//   BM_PointLinear/...      the shared-MLP shapes of PointNet++ alone, GFLOP/s
//   python3 tools/bench/bench_net3d_ref.py   the same branch in the PyTorch reference
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "src/kernels/ball_query.h"
#include "src/kernels/fps.h"
#include "src/kernels/fps_grid.h"
#include "src/kernels/point_linear.h"
#include "src/model/detector3d.h"
#include "src/runtime/npy.h"
#include "src/runtime/parallel.h"
#include "tests/net3d/room_input.h"

namespace mmism {
namespace {

std::string golden_dir() {
  if (const char* p = std::getenv("MMISM_NET3D_GOLDEN")) return std::string(p) + "/";
#ifdef MMISM_BINARY_DIR
  return std::string(MMISM_BINARY_DIR) + "/golden/net3d_golden/room/";
#else
  return "golden/net3d_golden/room/";
#endif
}

struct Fixture {
  test::RoomInput room{golden_dir()};
  std::unique_ptr<Detector3D> det = std::make_unique<Detector3D>(room.weights, room.cfg);
  std::vector<float> points;
  int npts = 0;
  Fixture() {
    const NpyArray pts = read_npy(room.dir + "det.points.npy");
    points = pts.to_float();
    npts = int(pts.shape[0]);
  }
  Det3DInput input() const { return room.input(); }
  static Fixture& get() {
    static Fixture f;
    return f;
  }
};

struct StageStats {
  std::vector<std::string> order;
  std::map<std::string, double> ms, gflop;
};
std::map<int, StageStats> g_stats;  // by threads

void BM_Det3D(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  auto state = f.det->make_state(threads);
  const Det3DInput in = f.input();
  std::vector<StageTime> times;
  times.reserve(128);
  f.det->run(in, *state, threads, &times);  // warm-up
  StageStats s;
  for (const StageTime& t : times) s.order.push_back(t.name);
  for (auto _ : st) {
    times.clear();
    f.det->run(in, *state, threads, &times);
    for (const StageTime& t : times) {
      s.ms[t.name] += t.ms;
      s.gflop[t.name] = t.gflop;
    }
  }
  const double n = double(st.iterations());
  for (auto& kv : s.ms) {
    kv.second /= n;
    st.counters[kv.first + "_ms"] = kv.second;
  }
  st.counters["boxes"] = double(Detector3D::boxes(*state).size());
  g_stats[threads] = s;
}
BENCHMARK(BM_Det3D)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(3.0)->UseRealTime();

void BM_Fps(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  const int dim = int(f.points.size() / f.npts);
  std::vector<float> scratch(fps_scratch_floats(f.npts, threads));
  std::vector<int32_t> out(2048);
  for (auto _ : st) furthest_point_sample(f.points.data(), dim, f.npts, 2048, out.data(), scratch.data(), threads);
}
BENCHMARK(BM_Fps)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The grid FPS the SA layers use (same indices, cells beyond reach skipped).
void BM_FpsGrid(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int dim = int(f.points.size() / f.npts);
  FpsGrid g;
  g.reserve(f.npts);
  std::vector<int32_t> out(2048);
  for (auto _ : st) g.run(f.points.data(), dim, f.npts, 2048, out.data());
}
BENCHMARK(BM_FpsGrid)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BallQuery(benchmark::State& st) {
  Fixture& f = Fixture::get();
  const int threads = int(st.range(0));
  const int dim = int(f.points.size() / f.npts);
  std::vector<float> scratch(fps_scratch_floats(f.npts, 1)), ctr(2048 * 3);
  std::vector<int32_t> inds(2048), idx(2048 * 64);
  furthest_point_sample(f.points.data(), dim, f.npts, 2048, inds.data(), scratch.data(), 1);
  for (int j = 0; j < 2048; ++j)
    for (int k = 0; k < 3; ++k) ctr[j * 3 + k] = f.points[size_t(inds[j]) * dim + k];
  BallQueryGrid g;
  g.reserve(f.npts, 64, 2);
  for (auto _ : st) {
    g.build(f.points.data(), dim, f.npts, 0.2f);
    g.query(ctr.data(), 3, 2048, 64, idx.data(), threads);
  }
}
BENCHMARK(BM_BallQuery)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// One shared-MLP layer over `rows` point-major rows (the per-block sizes of the SA loop are
// what run in the branch; this is the raw kernel throughput).
void BM_PointLinear(benchmark::State& st) {
  const int in = int(st.range(0)), out = int(st.range(1)), rows = int(st.range(2));
  const bool pool = st.range(3) != 0;
  const int threads = int(st.range(4));
  std::mt19937 g(1);
  std::normal_distribution<float> nd(0.f, 0.1f);
  std::vector<float> w(size_t(in) * out), b(out);
  for (auto& v : w) v = nd(g);
  PointLinear L(in, out, w, b, true);
  // Blocks of 512 rows as the SA loop, each thread over its own blocks (cache-resident).
  const int block = std::getenv("BLOCK") ? std::atoi(std::getenv("BLOCK")) : 512;
  std::vector<float> x(size_t(block) * in * threads), y(size_t(block) * L.out_padded() * threads);
  for (auto& v : x) v = nd(g);
  const int nblocks = rows / block;
  for (auto _ : st) {
    // Contiguous ranges of blocks per thread, as schedule(static).
    kern::parallel(threads, [&](int t, int nt) {
      const float* X = x.data() + size_t(t) * block * in;
      float* Y = y.data() + size_t(t) * block * L.out_padded();
      for (int bk = nblocks * t / nt; bk < nblocks * (t + 1) / nt; ++bk) {
        if (pool)
          L.run_maxpool(X, in, block, 16, Y, L.out_padded());
        else
          L.run(X, in, block, Y, L.out_padded());
      }
    });
  }
  st.counters["GFLOP/s"] = benchmark::Counter(L.flops(int64_t(nblocks) * block) * 1e-9 * st.iterations(),
                                               benchmark::Counter::kIsRate);
}
// SA1 layer 2 (64->64) and 3 (64->128 pooled), SA2 layers 2/3, SA3/4, FP, voting.
BENCHMARK(BM_PointLinear)
    ->ArgsProduct({{64}, {64}, {131072}, {0}, {1, 2}})
    ->ArgsProduct({{64}, {128}, {131072}, {1}, {1, 2}})
    ->ArgsProduct({{128}, {128}, {32768}, {0}, {1, 2}})
    ->ArgsProduct({{128}, {256}, {32768}, {1}, {1, 2}})
    ->ArgsProduct({{512}, {256}, {1024}, {0}, {1, 2}})
    ->ArgsProduct({{256}, {256}, {1024}, {0}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

bool is_cpu(const std::string& n) { return n.size() > 4 && n.compare(n.size() - 4, 4, " cpu") == 0; }

void print_rows(bool cpu, double* total, double* point_ops) {
  const StageStats& ref = g_stats.rbegin()->second;
  for (const std::string& name : ref.order) {
    if (is_cpu(name) != cpu) continue;
    std::printf("%-34s", name.c_str());
    int i = 0;
    for (auto& kv : g_stats) {
      const double ms = kv.second.ms.count(name) ? kv.second.ms.at(name) : 0;
      std::printf(" %9.3f", ms);
      if (i < 2 && total) total[i] += ms;
      if (i < 2 && point_ops &&
          (name.find(".fps") != std::string::npos || name.find(".ballq") != std::string::npos ||
           name.find(".group") != std::string::npos))
        point_ops[i] += ms;
      ++i;
    }
    const double gf = ref.gflop.count(name) ? ref.gflop.at(name) : 0;
    const double ms2 = ref.ms.count(name) ? ref.ms.at(name) : 0;
    if (gf > 0)
      std::printf(" %8.3f %10.1f\n", gf, gf / (ms2 * 1e-3));
    else
      std::printf("\n");
  }
}

void print_table() {
  if (g_stats.empty()) return;
  std::printf("\nStages, mean wall ms (3D branch, %s):\n", golden_dir().c_str());
  std::printf("%-34s", "stage");
  for (auto& kv : g_stats) std::printf(" %9s", (std::to_string(kv.first) + " thr").c_str());
  std::printf(" %8s %10s\n", "GFLOP", "GFLOP/s");
  double wall[2] = {0, 0}, cpu[2] = {0, 0}, pops[2] = {0, 0};
  print_rows(false, wall, nullptr);
  std::printf("%-34s", "total (wall)");
  for (size_t i = 0; i < g_stats.size() && i < 2; ++i) std::printf(" %9.3f", wall[i]);
  std::printf("\n\nCPU time of the parts of overlapped stages (summed over threads):\n");
  print_rows(true, cpu, pops);
  std::printf("%-34s", "fps + ball query + grouping");
  for (size_t i = 0; i < g_stats.size() && i < 2; ++i) std::printf(" %9.3f", pops[i]);
  std::printf("\n%-34s", "  share of the branch (1 thr)");
  if (wall[0] > 0) std::printf(" %8.1f%%", 100 * pops[0] / wall[0]);
  std::printf("\n");
}

}  // namespace
}  // namespace mmism

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    mmism::Fixture::get();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_net3d: %s\n(make the goldens first: ctest -R golden_net3d_golden, or set "
                         "MMISM_NET3D_GOLDEN to a case dir of tests/net3d/make_goldens.py)\n", e.what());
    return 2;
  }
  benchmark::RunSpecifiedBenchmarks();
  mmism::print_table();
  benchmark::Shutdown();
  return 0;
}
