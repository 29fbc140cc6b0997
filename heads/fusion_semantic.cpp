#include "heads/fusion_semantic.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "src/kernels/bilinear_gather.h"
#include "src/kernels/point_common.h"
#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

double clamp_coord(double g, int size) {
  if (std::isnan(g)) return 0.0;
  return std::min(std::max(g, 0.0), double(size - 1));  // +-inf clamp to the borders
}

}  // namespace

void sample_semantics(const float* xyz, int n, ConstCHW prob, const PinholeK& K,
                      const UprightFrame& frame, float* out, int64_t ldo) {
  const int H = prob.h, W = prob.w;
  const double fx = K.fx, fy = K.fy, cx = K.cx, cy = K.cy;
  // Chunks of points gathered in the order of their top image row (a stable counting sort),
  // each point into its own row of out: consecutive points then read the same lines of every
  // class plane, so the 150 planes (1.8 MB, more than L2) stream in about once per chunk
  // instead of once per few points. The values do not depend on the order.
  constexpr int kChunk = 256;
  BilinearTap taps[kChunk], sorted[kChunk];
  int32_t y_of[kChunk], rows[kChunk];
  constexpr int kMaxBins = 256;  // image rows sorted exactly; taller maps share bins
  int32_t start[kMaxBins + 1];
  const int bins = std::min(H, kMaxBins);
  for (int i0 = 0; i0 < n; i0 += kChunk) {
    const int nb = std::min(kChunk, n - i0);
    for (int b = 0; b < nb; ++b) {
      const int i = i0 + b;
      const double pu[3] = {xyz[i * 3 + 0], xyz[i * 3 + 1], xyz[i * 3 + 2]};
      double pc[3];
      frame.upright_to_camera(pu, pc);
      const double u = (fx * pc[0]) / pc[2] + cx, v = (fy * pc[1]) / pc[2] + cy;
      const double gx = clamp_coord((u + 0.5) / 4.0 - 0.5, W), gy = clamp_coord((v + 0.5) / 4.0 - 0.5, H);
      const int x0 = int(std::floor(gx)), y0 = int(std::floor(gy));
      const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
      const double ax = gx - x0, ay = gy - y0;
      BilinearTap& t = taps[b];
      t.off[0] = y0 * W + x0, t.off[1] = y0 * W + x1, t.off[2] = y1 * W + x0, t.off[3] = y1 * W + x1;
      t.w[0] = 1.0 - ax, t.w[1] = ax, t.w[2] = 1.0 - ay, t.w[3] = ay;
      y_of[b] = int32_t(int64_t(y0) * bins / H);
    }
    std::fill(start, start + bins + 1, 0);
    for (int b = 0; b < nb; ++b) ++start[y_of[b] + 1];
    for (int y = 0; y < bins; ++y) start[y + 1] += start[y];
    for (int b = 0; b < nb; ++b) {
      const int k = start[y_of[b]]++;
      sorted[k] = taps[b];
      rows[k] = i0 + b;
    }
    bilinear_gather_rows(prob, sorted, rows, nb, out, ldo);
  }
}

SemanticFusion::SemanticFusion(const WeightsFile& w, const std::string& prefix, int seed_c, int sem_c,
                               int num_seeds)
    : seed_c_(seed_c), sem_c_(sem_c), n_(num_seeds) {
  sem_pad_ = pointops::round_up(sem_c, pointops::kLanes);
  conv_ = load_point_linear(w, prefix + ".conv", Bias::No, prefix + ".bn", seed_c + sem_c, seed_c, true);
}

void SemanticFusion::plan(Work& wk) const {
  const int n = n_;
  wk.sem.resize({n, sem_pad_});
  wk.sem.fill(0.f);
  wk.out.resize({n, conv_.out_padded()});
  wk.out.fill(0.f);
}

void SemanticFusion::run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob,
                              const PinholeK& K, const UprightFrame& frame, Work& wk, int r0, int r1,
                              double* ms) const {
  if (r1 <= r0) return;
  const auto t0 = std::chrono::steady_clock::now();
  float* sem = wk.sem.data() + int64_t(r0) * sem_pad_;
  sample_semantics(seed_xyz + 3 * r0, r1 - r0, prob, K, frame, sem, sem_pad_);
  const auto t1 = std::chrono::steady_clock::now();
  // [seed || sem] as one row, the seed features read in place.
  conv_.run_concat(seed_feat + r0 * ld, ld, seed_c_, sem, sem_pad_, r1 - r0,
                   wk.out.data() + int64_t(r0) * conv_.out_padded(), conv_.out_padded());
  if (ms) {
    ms[0] += std::chrono::duration<double, std::milli>(t1 - t0).count();
    ms[1] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  }
}

void SemanticFusion::run(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob,
                         const PinholeK& K, const UprightFrame& frame, Work& wk, int threads) const {
  const int n = n_;
  const int nt = std::max(1, std::min(threads, n / 64));
  kern::parallel(nt, [&](int i, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n / 8 + team - 1) / team * 8;
    run_rows(seed_xyz, seed_feat, ld, prob, K, frame, wk, std::min(n, i * per), std::min(n, (i + 1) * per),
             nullptr);
  });
}

}  // namespace mmism
