#include "backbones/pointnet2_sa.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "src/kernels/fps.h"
#include "src/kernels/point_common.h"
#include "src/kernels/xyz_linear_relu.h"
#include "src/layers/load_layers.h"
#include "src/runtime/stage_timer.h"

namespace mmism {
namespace {

constexpr int kBlockRows = 512;  // rows (centre x slot) per cache block of layers 2-3
constexpr int kFpsGridMinPoints = 512;
// Rows per chunk of the per-point table (a multiple of 8: chunked, PointLinear computes the
// same bits as in one call).
constexpr int kTableChunk = 256;
// Up to this many input features, layer 1's feature part is computed per grouped row from the
// raw features (l1f_ on the centre's gathered rows: a few multiply-adds) instead of gathered from
// a per-point table (sa1: a 5 MB table read at scattered rows costs more than recomputing).
constexpr int kOnTheFlyMaxFeatures = 8;

double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

SetAbstraction::SetAbstraction(const WeightsFile& w, const std::string& prefix, const SASpec& spec,
                               const std::string& timing_name)
    : spec_(spec), prefix_(prefix) {
  // The parts get a short name (after the last '.'), <= 15 characters so that StageTime's
  // std::string stays in its small-string buffer: run() allocates nothing even with timings.
  const std::string t = timing_name.empty() ? prefix : timing_name;
  const std::string p = t.substr(t.rfind('.') + 1).substr(0, 5);
  tnames_[0] = t;
  tnames_[1] = p + ".fps cpu";
  tnames_[2] = p + ".ballq cpu";
  tnames_[3] = p + ".group cpu";
  tnames_[4] = p + ".mlp cpu";
  tnames_[5] = p + ".sampling";
  const std::string m = prefix + ".mlp_module.layer";
  std::vector<float> wt, b;
  const int in1 = 3 + spec.in_features;
  load_folded_conv1x1(w, m + "0.conv", Bias::No, m + "0.bn.bn", in1, spec.c1, wt, b);
  c1_pad_ = pointops::round_up(spec.c1, PointLinear::kStrip);
  w1x_.assign(size_t(3) * c1_pad_, 0.f);
  b1_.assign(c1_pad_, 0.f);
  std::vector<float> wf(size_t(spec.c1) * spec.in_features);
  for (int o = 0; o < spec.c1; ++o) {
    for (int k = 0; k < 3; ++k) w1x_[size_t(k) * c1_pad_ + o] = wt[size_t(o) * in1 + k];
    for (int k = 0; k < spec.in_features; ++k) wf[size_t(o) * spec.in_features + k] = wt[size_t(o) * in1 + 3 + k];
    b1_[o] = b[o];
  }
  table_ = spec.in_features > kOnTheFlyMaxFeatures;
  if (spec.in_features > 0) l1f_ = PointLinear(spec.in_features, spec.c1, wf, {}, false);
  l2_ = load_point_linear(w, m + "1.conv", Bias::No, m + "1.bn.bn", spec.c1, spec.c2, true);
  l3_ = load_point_linear(w, m + "2.conv", Bias::No, m + "2.bn.bn", spec.c2, spec.c3, true);
  // Their inputs come from a ReLU, and a centre's neighbours often share zero channels.
  l2_.set_skip_zero_columns(true);
  l3_.set_skip_zero_columns(true);
  // Whole centres per block; nsample is a multiple of 8 for the fused pooling.
  block_centres_ = std::max(1, kBlockRows / spec.nsample);
  if (spec.nsample % PointLinear::kRows != 0)
    throw WeightsError(prefix + ": nsample " + std::to_string(spec.nsample) + " is not a multiple of 8");
}

void SetAbstraction::plan(Work& wk, int max_threads) const { plan_points(wk, spec_.max_points, max_threads); }

double SetAbstraction::gflop(int n) const {
  const int64_t rows = int64_t(spec_.npoint) * spec_.nsample;
  // Layer 1's feature part counted once per point on either path (the nominal model FLOPs).
  const double l1f = 2.0 * double(n) * spec_.in_features * spec_.c1;
  return (l2_.flops(rows) + l3_.flops(rows) + l1f) * 1e-9;
}

void SetAbstraction::plan_points(Work& wk, int max_points, int max_threads) const {
  const SASpec& s = spec_;
  wk.threads = std::max(1, max_threads);
  wk.max_points = max_points;
  wk.thread_ms.assign(size_t(wk.threads), {});
  wk.inds.assign(s.npoint, 0);
  wk.new_xyz.resize({s.npoint, 3});
  wk.new_xyz.fill(0.f);
  wk.ball.assign(size_t(s.npoint) * s.nsample, 0);
  wk.pf.resize({uses_table() ? std::max(max_points, 1) : 1, c1_pad_});
  wk.pf.fill(0.f);
  const bool per_row = !uses_table() && s.in_features > 0;
  wk.row_feat.resize({per_row ? wk.threads * s.nsample * s.in_features : 1});
  wk.row_feat.fill(0.f);
  wk.row_part.resize({per_row ? wk.threads * s.nsample * c1_pad_ : 1});
  wk.row_part.fill(0.f);
  wk.pooled.resize({s.npoint, l3_.out_padded()});
  wk.pooled.fill(0.f);
  const int rows = block_centres_ * s.nsample;
  wk.h1.resize({wk.threads, rows, c1_pad_});
  wk.h1.fill(0.f);
  wk.h2.resize({wk.threads, rows, l2_.out_padded()});
  wk.h2.fill(0.f);
  wk.owner.assign(size_t(wk.threads) * (rows / 8 + 1), 0);
  wk.fps_scratch.resize({int64_t(fps_scratch_floats(max_points, 1))});
  wk.fps_scratch.fill(0.f);
  wk.fps_grid.reserve(max_points);
  wk.grid.reserve(max_points, s.nsample, wk.threads);
}

void SetAbstraction::gather_rows(const float* xyz, int xs, const float* feat, int64_t ldf, const float* centre,
                                 const int32_t* ids, int nrows, Work& wk, int tid, float* H1) const {
  GroupSource src;
  src.xyz = xyz, src.xs = xs;
  Layer1Weights w;
  w.w = w1x_.data(), w.b = b1_.data(), w.n = c1_pad_;
  if (uses_table()) {
    src.pf = wk.pf.data(), src.ldpf = c1_pad_;
  } else if (spec_.in_features > 0) {
    // The rows' raw features, then l1f_ over them: row q of the result is what the per-point
    // table would hold for ids[q] (the same kernel on the same values).
    const int kf = spec_.in_features;
    float* raw = wk.row_feat.data() + int64_t(tid) * spec_.nsample * kf;
    float* part = wk.row_part.data() + int64_t(tid) * spec_.nsample * c1_pad_;
    for (int q = 0; q < nrows; ++q) std::copy_n(feat + int64_t(ids[q]) * ldf, kf, raw + int64_t(q) * kf);
    l1f_.run(raw, kf, nrows, part, c1_pad_);
    src.pf = part, src.ldpf = c1_pad_, src.by_row = true;
  }
  grouped_layer1(src, w, centre, spec_.radius, ids, nrows, H1, c1_pad_);
}

void SetAbstraction::query_centres(const float* xyz, int xs, int j0, int j1, Work& wk, int tid) const {
  for (int j = j0; j < j1; ++j)
    for (int k = 0; k < 3; ++k) wk.new_xyz[j * 3 + k] = xyz[int64_t(wk.inds[j]) * xs + k];
  wk.grid.query_range(wk.new_xyz.data(), 3, j0, j1, spec_.nsample, wk.ball.data(), tid);
}

void SetAbstraction::process_block(const float* xyz, int xs, const float* feat, int64_t ldf, int blk,
                                   bool queried, Work& wk, int tid, double* ms) const {
  const SASpec& s = spec_;
  const int64_t ld1 = c1_pad_, ld2 = l2_.out_padded(), ld3 = l3_.out_padded();
  const int rows_max = block_centres_ * s.nsample;
  float* H1 = wk.h1.data() + int64_t(tid) * rows_max * ld1;
  float* H2 = wk.h2.data() + int64_t(tid) * rows_max * ld2;
  int32_t* owner = wk.owner.data() + size_t(tid) * (rows_max / 8 + 1);
  int j0, j1;
  block_range(blk, &j0, &j1);
  const double t0 = now_ms();
  if (!queried) query_centres(xyz, xs, j0, j1, wk, tid);
  const double t1 = now_ms();
  int rows = 0;
  for (int j = j0; j < j1; ++j) {
    const int32_t* ids = wk.ball.data() + int64_t(j) * s.nsample;
    int cnt = 1;  // distinct hits: the slots after them repeat slot 0
    while (cnt < s.nsample && ids[cnt] != ids[0]) ++cnt;
    const int nrows = std::min(s.nsample, pointops::round_up(cnt, PointLinear::kRows));
    gather_rows(xyz, xs, feat, ldf, wk.new_xyz.data() + j * 3, ids, nrows, wk, tid, H1 + int64_t(rows) * ld1);
    for (int t = 0; t < nrows / 8; ++t) owner[rows / 8 + t] = j - j0;
    rows += nrows;
  }
  const double t2 = now_ms();
  float* pooled = wk.pooled.data() + int64_t(j0) * ld3;
  std::fill(pooled, pooled + int64_t(j1 - j0) * ld3, 0.f);
  l2_.run(H1, ld1, rows, H2, ld2);
  l3_.run_maxpool_tiles(H2, ld2, rows / 8, owner, pooled, ld3);
  const double t3 = now_ms();
  ms[1] += t1 - t0, ms[2] += t2 - t1, ms[3] += t3 - t2;
}

namespace {
constexpr int kTailBlocks = 2;  // the last blocks' worth of centres split finer
constexpr int kTailSplit = 4;   // into this many pieces each

// The split of a layer's centres: `head` whole blocks of bc, then pieces of `piece` centres.
struct BlockSplit {
  int bc, head, piece;
};
BlockSplit block_split(int npoint, int bc) {
  const int whole = (npoint + bc - 1) / bc;
  return {bc, std::max(0, whole - kTailBlocks), std::max(1, bc / kTailSplit)};
}
}  // namespace

int SetAbstraction::num_blocks() const {
  const auto [bc, head, piece] = block_split(spec_.npoint, block_centres_);
  return head + (spec_.npoint - head * bc + piece - 1) / piece;
}

void SetAbstraction::block_range(int b, int* j0, int* j1) const {
  const auto [bc, head, piece] = block_split(spec_.npoint, block_centres_);
  *j0 = b < head ? b * bc : head * bc + (b - head) * piece;
  *j1 = std::min(spec_.npoint, *j0 + (b < head ? bc : piece));
}

void SetAbstraction::sample(const float* xyz, int xs, int n, Work& wk, std::atomic<int>* ready) const {
  // The grid pays off from a few hundred points on; both give the same indices.
  if (n >= kFpsGridMinPoints)
    wk.fps_grid.run(xyz, xs, n, spec_.npoint, wk.inds.data(), ready, block_centres_);
  else
    furthest_point_sample_publish(xyz, xs, n, spec_.npoint, wk.inds.data(), wk.fps_scratch.data(), ready,
                                  block_centres_);
}

void SetAbstraction::build_grid(const float* xyz, int xs, int n, Work& wk, double* ms) const {
  const double t0 = now_ms();
  wk.grid.build(xyz, xs, n, spec_.radius);
  ms[1] += now_ms() - t0;
}

void SetAbstraction::table_rows(const float* feat, int64_t ldf, int r0, int r1, Work& wk, double* ms) const {
  const double t0 = now_ms();
  if (uses_table() && r1 > r0) l1f_.run(feat + r0 * ldf, ldf, r1 - r0, wk.pf.data() + int64_t(r0) * c1_pad_, c1_pad_);
  ms[3] += now_ms() - t0;
}

namespace {
// Waits for an atomic to reach a value: spin briefly, then yield (robust on a busy machine).
void wait_for(const std::atomic<int>& a, int value) {
  for (int spins = 0; a.load(std::memory_order_acquire) < value; ++spins) {
    if (spins < 2000) {
      pointops::spin_pause();
    } else {
      std::this_thread::yield();
    }
  }
}
}  // namespace

void SetAbstraction::begin(int n, Work& wk) const {
  if (n > wk.max_points) plan_points(wk, n, wk.threads);  // beyond the plan: grow once
  std::fill(wk.thread_ms.begin(), wk.thread_ms.end(), std::array<double, 4>{});
  wk.sampled = Work::Sampled::kNone;
}

void SetAbstraction::run(const float* xyz, int xs, int n, const float* feat, int64_t ldf, Work& wk,
                         int threads, std::vector<StageTime>* timings) const {
  const double t_start = now_ms();
  begin(n, wk);
  group(xyz, xs, n, feat, ldf, wk, threads, t_start, timings);
}

void SetAbstraction::run_sampling(const float* xyz, int xs, int n, Work& wk, bool ball_query,
                                  std::vector<StageTime>* timings) const {
  const double t0 = now_ms();
  begin(n, wk);
  double* my = wk.thread_ms[0].data();  // one thread: slot 0 (run_grouping's thread 0 adds to it)
  sample(xyz, xs, n, wk, nullptr);
  const double t1 = now_ms();
  my[0] += t1 - t0;
  build_grid(xyz, xs, n, wk, my);
  if (ball_query) {
    const double t2 = now_ms();
    query_centres(xyz, xs, 0, spec_.npoint, wk, 0);
    my[1] += now_ms() - t2;
  }
  wk.sampled = ball_query ? Work::Sampled::kBalls : Work::Sampled::kCentres;
  if (timings) timings->push_back({tnames_[5], now_ms() - t0, 0});
}

void SetAbstraction::run_grouping(const float* xyz, int xs, int n, const float* feat, int64_t ldf,
                                  Work& wk, int threads, std::vector<StageTime>* timings) const {
  if (wk.sampled == Work::Sampled::kNone || n > wk.max_points)
    throw std::logic_error(prefix_ + ": run_grouping() without a run_sampling() of its input");
  group(xyz, xs, n, feat, ldf, wk, threads, now_ms(), timings);
}

void SetAbstraction::group(const float* xyz, int xs, int n, const float* feat, int64_t ldf, Work& wk,
                           int threads, double t_start, std::vector<StageTime>* timings) const {
  const SASpec& s = spec_;
  threads = std::max(1, std::min({threads, wk.threads, wk.grid.max_threads()}));
  const int nblocks = num_blocks();
  const bool sampled = wk.sampled != Work::Sampled::kNone;
  const bool queried = wk.sampled == Work::Sampled::kBalls;
  wk.sampled = Work::Sampled::kNone;  // used up by this run
  // Per thread: fps, ball query, grouping, mlp (ms of each thread's own work).
  auto& ms = wk.thread_ms;
  if (threads == 1) {
    if (!sampled) {
      const double t0 = now_ms();
      sample(xyz, xs, n, wk, nullptr);
      ms[0][0] += now_ms() - t0;
      build_grid(xyz, xs, n, wk, ms[0].data());
    }
    table_rows(feat, ldf, 0, n, wk, ms[0].data());
    for (int b = 0; b < nblocks; ++b) process_block(xyz, xs, feat, ldf, b, queried, wk, 0, ms[0].data());
  } else {
    // Thread 0 runs FPS and publishes centres; thread 1 bins the points; the per-point part of
    // layer 1 goes in chunks to whichever is free first (FPS or the grid is the longer one,
    // depending on the layer); then every thread takes blocks of centres as FPS releases them.
    // FPS is sequential, so this hides it behind the MLP instead of splitting it. After a
    // run_sampling() every centre is released and the grid built from the start.
    std::atomic<int> ready{sampled ? s.npoint : 0}, grid_built{sampled ? 1 : 0}, chunk{0},
        chunks_done{0}, next{0};
    const int nchunks = uses_table() ? (n + kTableChunk - 1) / kTableChunk : 0;
    kern::parallel(threads, [&](int tid, int team) {
      double* my = ms[tid].data();
      if (tid == 0 && !sampled) {
        const double t0 = now_ms();
        sample(xyz, xs, n, wk, &ready);
        my[0] += now_ms() - t0;
      }
      if ((tid == 1 || team == 1) && !sampled) {  // team 1: the runtime gave no second thread
        build_grid(xyz, xs, n, wk, my);
        grid_built.store(1, std::memory_order_release);
      }
      for (int c; (c = chunk.fetch_add(1, std::memory_order_relaxed)) < nchunks;) {
        table_rows(feat, ldf, c * kTableChunk, std::min(n, (c + 1) * kTableChunk), wk, my);
        chunks_done.fetch_add(1, std::memory_order_release);
      }
      wait_for(grid_built, 1);
      // A thread done with its table chunks first takes its first block and runs that block's
      // ball query (which needs no table) while the last chunk is still being computed.
      int b = next.fetch_add(1, std::memory_order_relaxed);
      bool b_queried = queried;
      if (b < nblocks && !queried && chunks_done.load(std::memory_order_acquire) < nchunks) {
        int j0, j1;
        block_range(b, &j0, &j1);
        wait_for(ready, j1);
        const double t0 = now_ms();
        query_centres(xyz, xs, j0, j1, wk, tid);
        my[1] += now_ms() - t0;
        b_queried = true;
      }
      wait_for(chunks_done, nchunks);
      for (; b < nblocks; b = next.fetch_add(1, std::memory_order_relaxed), b_queried = queried) {
        int j0, j1;
        block_range(b, &j0, &j1);
        wait_for(ready, j1);
        process_block(xyz, xs, feat, ldf, b, b_queried, wk, tid, my);
      }
    });
  }
  const double wall = now_ms() - t_start;
  if (timings) {
    double sum[4] = {0, 0, 0, 0};
    for (int t = 0; t < threads; ++t)
      for (int k = 0; k < 4; ++k) sum[k] += ms[t][k];
    const double gf = gflop(n);
    // Wall time of the layer, then the CPU time of its parts (overlapped when threads > 1).
    timings->push_back({tnames_[0], wall, gf});
    timings->push_back({tnames_[1], sum[0], 0});
    timings->push_back({tnames_[2], sum[1], 0});
    timings->push_back({tnames_[3], sum[2], 0});
    timings->push_back({tnames_[4], sum[3], gf});
  }
}

}  // namespace mmism
