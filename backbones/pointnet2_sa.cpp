#include "backbones/pointnet2_sa.h"

#include <algorithm>
#include <chrono>

#include "backbones/pointnet2_fps.h"
#include "runtime/stage_timer.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mmism {
namespace {

constexpr int kBlockRows = 512;  // rows (centre x slot) per cache block of layers 2-3

double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

SetAbstraction::SetAbstraction(const WeightsFile& w, const std::string& prefix, const SASpec& spec)
    : spec_(spec), prefix_(prefix) {
  const std::string m = prefix + ".mlp_module.layer";
  std::vector<float> wt, b;
  const int in1 = 3 + spec.in_features;
  load_folded_conv1x1(w, m + "0.conv", m + "0.bn.bn", in1, spec.c1, wt, b);
  c1_pad_ = (spec.c1 + PointLinear::kStrip - 1) / PointLinear::kStrip * PointLinear::kStrip;
  w1x_.assign(size_t(3) * c1_pad_, 0.f);
  b1_.assign(c1_pad_, 0.f);
  std::vector<float> wf(size_t(spec.c1) * spec.in_features);
  for (int o = 0; o < spec.c1; ++o) {
    for (int k = 0; k < 3; ++k) w1x_[size_t(k) * c1_pad_ + o] = wt[size_t(o) * in1 + k];
    for (int k = 0; k < spec.in_features; ++k) wf[size_t(o) * spec.in_features + k] = wt[size_t(o) * in1 + 3 + k];
    b1_[o] = b[o];
  }
  if (spec.in_features > 0) l1f_ = PointLinear(spec.in_features, spec.c1, wf, {}, false);
  l2_ = load_point_linear(w, m + "1.conv", m + "1.bn.bn", spec.c1, spec.c2, true);
  l3_ = load_point_linear(w, m + "2.conv", m + "2.bn.bn", spec.c2, spec.c3, true);
  // Whole centres per block; nsample is a multiple of 8 for the fused pooling.
  block_centres_ = std::max(1, kBlockRows / spec.nsample);
  if (spec.nsample % PointLinear::kRows != 0)
    throw WeightsError(prefix + ": nsample " + std::to_string(spec.nsample) + " is not a multiple of 8");
}

void SetAbstraction::plan(SAWork& wk, int max_points, int threads) const {
  const SASpec& s = spec_;
  wk.threads = std::max(1, threads);
  wk.inds.assign(s.npoint, 0);
  wk.new_xyz.resize({s.npoint, 3});
  wk.new_xyz.fill(0.f);
  wk.ball.assign(size_t(s.npoint) * s.nsample, 0);
  wk.pf.resize({std::max(max_points, 1), c1_pad_});
  wk.pf.fill(0.f);
  wk.pooled.resize({s.npoint, l3_.out_padded()});
  wk.pooled.fill(0.f);
  const int rows = block_centres_ * s.nsample;
  wk.h1.resize({wk.threads, rows, c1_pad_});
  wk.h1.fill(0.f);
  wk.h2.resize({wk.threads, rows, l2_.out_padded()});
  wk.h2.fill(0.f);
  wk.fps_scratch.resize({int64_t(fps_scratch_floats(max_points))});
  wk.fps_scratch.fill(0.f);
  wk.grid.reserve(max_points, s.nsample, wk.threads);
}

double SetAbstraction::mlp_flops() const {
  const SASpec& s = spec_;
  const double rows = double(s.npoint) * s.nsample;
  return l2_.flops(int64_t(rows)) + l3_.flops(int64_t(rows)) + 2.0 * rows * 3 * s.c1;
}

void SetAbstraction::run(const float* xyz, int xs, int n, const float* feat, int64_t ldf, SAWork& wk,
                         int threads, const std::string& name, std::vector<StageTime>* timings) const {
  const SASpec& s = spec_;
  StageTimer timer(timings);
  threads = std::max(1, std::min(threads, wk.threads));
  {
    auto t = timer.scope(name + ".fps");
    furthest_point_sample(xyz, xs, n, s.npoint, wk.inds.data(), wk.fps_scratch.data(), threads);
    for (int j = 0; j < s.npoint; ++j)
      for (int k = 0; k < 3; ++k) wk.new_xyz[j * 3 + k] = xyz[int64_t(wk.inds[j]) * xs + k];
  }
  {
    auto t = timer.scope(name + ".ball_query");
    wk.grid.build(xyz, xs, n, s.radius);
    wk.grid.query(wk.new_xyz.data(), 3, s.npoint, s.nsample, wk.ball.data(), threads);
  }
  const int64_t ld1 = c1_pad_, ld2 = l2_.out_padded(), ld3 = l3_.out_padded();
  double t_pf0 = now_ms();
  if (s.in_features > 0) l1f_.run_parallel(feat, ldf, n, wk.pf.data(), ld1, threads);
  const double t_pf = now_ms() - t_pf0;

  // Fused grouping + layers 2-3 + max-pool per block of centres.
  const int nblocks = (s.npoint + block_centres_ - 1) / block_centres_;
  double gather_ms[64] = {0}, mlp_ms[64] = {0};
  const double t0 = now_ms();
#pragma omp parallel num_threads(threads) if (threads > 1)
  {
#ifdef _OPENMP
    const int tid = omp_get_thread_num();
#else
    const int tid = 0;
#endif
    const int rows_max = block_centres_ * s.nsample;
    float* H1 = wk.h1.data() + int64_t(tid) * rows_max * ld1;
    float* H2 = wk.h2.data() + int64_t(tid) * rows_max * ld2;
    const float r = s.radius;
    const bool has_f = s.in_features > 0;
    const float* W0 = w1x_.data();
    const float* W1 = W0 + c1_pad_;
    const float* W2 = W1 + c1_pad_;
    const float* B = b1_.data();
    const float* PF = wk.pf.data();
#pragma omp for schedule(dynamic, 2)
    for (int blk = 0; blk < nblocks; ++blk) {
      const int j0 = blk * block_centres_, j1 = std::min(s.npoint, j0 + block_centres_);
      const int rows = (j1 - j0) * s.nsample;
      const double ta = now_ms();
      for (int j = j0; j < j1; ++j) {
        const float cx = wk.new_xyz[j * 3 + 0], cy = wk.new_xyz[j * 3 + 1], cz = wk.new_xyz[j * 3 + 2];
        const int32_t* ids = wk.ball.data() + int64_t(j) * s.nsample;
        for (int q = 0; q < s.nsample; ++q) {
          const int32_t p = ids[q];
          const float* px = xyz + int64_t(p) * xs;
          // (x - c) / r as a division, as the reference's normalize_xyz.
          const float gx = (px[0] - cx) / r, gy = (px[1] - cy) / r, gz = (px[2] - cz) / r;
          float* h = H1 + int64_t((j - j0) * s.nsample + q) * ld1;
          if (has_f) {
            const float* f = PF + int64_t(p) * ld1;
            for (int c = 0; c < ld1; ++c) {
              const float v = f[c] + ((gx * W0[c] + gy * W1[c]) + gz * W2[c]) + B[c];
              h[c] = v > 0.f ? v : 0.f;
            }
          } else {
            for (int c = 0; c < ld1; ++c) {
              const float v = ((gx * W0[c] + gy * W1[c]) + gz * W2[c]) + B[c];
              h[c] = v > 0.f ? v : 0.f;
            }
          }
        }
      }
      const double tb = now_ms();
      l2_.run(H1, ld1, rows, H2, ld2);
      l3_.run_maxpool(H2, ld2, rows, s.nsample, wk.pooled.data() + int64_t(j0) * ld3, ld3);
      const double tc = now_ms();
      if (tid < 64) gather_ms[tid] += tb - ta, mlp_ms[tid] += tc - tb;
    }
  }
  const double wall = now_ms() - t0;
  if (timings) {
    double g = 0, m = 0;
    for (int t = 0; t < 64; ++t) g += gather_ms[t], m += mlp_ms[t];
    const double frac = (g + m) > 0 ? g / (g + m) : 0;
    // The fused loop's wall time, split by the measured share of gathering in it.
    timings->push_back({name + ".group", wall * frac, 0});
    const double rows = double(s.npoint) * s.nsample;
    const double gf = (l2_.flops(int64_t(rows)) + l3_.flops(int64_t(rows)) +
                       (s.in_features > 0 ? l1f_.flops(n) : 0.0)) * 1e-9;
    timings->push_back({name + ".mlp", wall * (1 - frac) + t_pf, gf});
  }
}

}  // namespace mmism
