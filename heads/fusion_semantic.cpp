#include "heads/fusion_semantic.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "src/kernels/point_common.h"
#include "src/layers/load_layers.h"
#include "src/runtime/stage_timer.h"

namespace mmism {
namespace {

double clamp_coord(double g, int size) {
  if (std::isnan(g)) return 0.0;
  return std::min(std::max(g, 0.0), double(size - 1));  // +-inf clamp to the borders
}

}  // namespace

void sample_semantics(const float* xyz, int n, ConstCHW prob, const PinholeK& K,
                      const UprightFrame& frame, float* out, int64_t ldo) {
  const int C = prob.c, H = prob.h, W = prob.w;
  const double fx = K.fx, fy = K.fy, cx = K.cx, cy = K.cy;
  // Blocks of points, channel-outer inside a block: each class plane is read while it is in
  // cache instead of 150 planes per point.
  constexpr int kBlock = 64;
  int32_t off[kBlock][4];
  double wgt[kBlock][4];
  for (int i0 = 0; i0 < n; i0 += kBlock) {
    const int nb = std::min(kBlock, n - i0);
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
      off[b][0] = y0 * W + x0, off[b][1] = y0 * W + x1, off[b][2] = y1 * W + x0, off[b][3] = y1 * W + x1;
      wgt[b][0] = 1.0 - ax, wgt[b][1] = ax, wgt[b][2] = 1.0 - ay, wgt[b][3] = ay;
    }
    int b0 = 0;
#ifdef __AVX512F__
    // Eight points at a time: gather the four taps, bilinear in float64, scatter into the rows.
    for (; b0 + 8 <= nb; b0 += 8) {
      __m256i o[4];
      __m512d w[4];
      alignas(32) int32_t tmp[4][8];
      alignas(64) double wt[4][8];
      for (int b = 0; b < 8; ++b)
        for (int t = 0; t < 4; ++t) tmp[t][b] = off[b0 + b][t], wt[t][b] = wgt[b0 + b][t];
      for (int t = 0; t < 4; ++t) o[t] = _mm256_load_si256(reinterpret_cast<const __m256i*>(tmp[t])), w[t] = _mm512_load_pd(wt[t]);
      const __m256i rows = _mm256_mullo_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_set1_epi32(int(ldo)));
      float* base = out + int64_t(i0 + b0) * ldo;
      for (int c = 0; c < C; ++c) {
        const float* p = prob.channel(c);
        const __m512d p00 = _mm512_cvtps_pd(_mm256_i32gather_ps(p, o[0], 4));
        const __m512d p01 = _mm512_cvtps_pd(_mm256_i32gather_ps(p, o[1], 4));
        const __m512d p10 = _mm512_cvtps_pd(_mm256_i32gather_ps(p, o[2], 4));
        const __m512d p11 = _mm512_cvtps_pd(_mm256_i32gather_ps(p, o[3], 4));
        const __m512d top = _mm512_add_pd(_mm512_mul_pd(w[0], p00), _mm512_mul_pd(w[1], p01));
        const __m512d bot = _mm512_add_pd(_mm512_mul_pd(w[0], p10), _mm512_mul_pd(w[1], p11));
        const __m256 v = _mm512_cvtpd_ps(_mm512_add_pd(_mm512_mul_pd(w[2], top), _mm512_mul_pd(w[3], bot)));
        _mm256_i32scatter_ps(base + c, rows, v, 4);
      }
    }
#endif
    for (int c = 0; c < C; ++c) {
      const float* p = prob.channel(c);
      for (int b = b0; b < nb; ++b) {
        // (1-ay)*((1-ax)*P00 + ax*P01) + ay*((1-ax)*P10 + ax*P11) in float64, as det3d.py.
        const double top = wgt[b][0] * double(p[off[b][0]]) + wgt[b][1] * double(p[off[b][1]]);
        const double bot = wgt[b][0] * double(p[off[b][2]]) + wgt[b][1] * double(p[off[b][3]]);
        out[int64_t(i0 + b) * ldo + c] = float(wgt[b][2] * top + wgt[b][3] * bot);
      }
    }
  }
}

SemanticFusion::SemanticFusion(const WeightsFile& w, const std::string& prefix, int seed_c, int sem_c)
    : seed_c_(seed_c), sem_c_(sem_c) {
  in_pad_ = pointops::round_up(seed_c + sem_c, pointops::kLanes);
  conv_ = load_point_linear(w, prefix + ".conv", Bias::No, prefix + ".bn", seed_c + sem_c, seed_c, true);
}

void SemanticFusion::plan(FusionWork& wk, int n) const {
  wk.x.resize({n, in_pad_});
  wk.x.fill(0.f);
  wk.out.resize({n, conv_.out_padded()});
  wk.out.fill(0.f);
}

void SemanticFusion::run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob,
                              const PinholeK& K, const UprightFrame& frame, FusionWork& wk, int r0, int r1,
                              double* ms) const {
  if (r1 <= r0) return;
  const auto t0 = std::chrono::steady_clock::now();
  float* X = wk.x.data() + int64_t(r0) * in_pad_;
  for (int i = r0; i < r1; ++i)
    std::memcpy(wk.x.data() + int64_t(i) * in_pad_, seed_feat + i * ld, sizeof(float) * seed_c_);
  sample_semantics(seed_xyz + 3 * r0, r1 - r0, prob, K, frame, X + seed_c_, in_pad_);
  const auto t1 = std::chrono::steady_clock::now();
  conv_.run(X, in_pad_, r1 - r0, wk.out.data() + int64_t(r0) * conv_.out_padded(), conv_.out_padded());
  if (ms) {
    ms[0] += std::chrono::duration<double, std::milli>(t1 - t0).count();
    ms[1] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  }
}

void SemanticFusion::run(const float* seed_xyz, int n, const float* seed_feat, int64_t ld,
                         ConstCHW prob, const PinholeK& K, const UprightFrame& frame, FusionWork& wk,
                         int threads, std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  auto t = timer.scope("fusion", conv_.flops(n) * 1e-9);
  const int nt = std::max(1, std::min(threads, n / 64));
  kern::parallel(nt, [&](int i, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n / 8 + team - 1) / team * 8;
    run_rows(seed_xyz, seed_feat, ld, prob, K, frame, wk, std::min(n, i * per), std::min(n, (i + 1) * per),
             nullptr);
  });
}

}  // namespace mmism
