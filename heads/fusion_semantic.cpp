#include "heads/fusion_semantic.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "runtime/stage_timer.h"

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
  for (int i = 0; i < n; ++i) {
    const double pu[3] = {xyz[i * 3 + 0], xyz[i * 3 + 1], xyz[i * 3 + 2]};
    double pc[3];
    frame.upright_to_camera(pu, pc);
    const double u = (fx * pc[0]) / pc[2] + cx, v = (fy * pc[1]) / pc[2] + cy;
    const double gx = clamp_coord((u + 0.5) / 4.0 - 0.5, W), gy = clamp_coord((v + 0.5) / 4.0 - 0.5, H);
    const int x0 = int(std::floor(gx)), y0 = int(std::floor(gy));
    const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
    const double ax = gx - x0, ay = gy - y0;
    const int64_t o00 = int64_t(y0) * W + x0, o01 = int64_t(y0) * W + x1;
    const int64_t o10 = int64_t(y1) * W + x0, o11 = int64_t(y1) * W + x1;
    float* o = out + i * ldo;
    for (int c = 0; c < C; ++c) {
      const float* p = prob.channel(c);
      const double top = (1.0 - ax) * double(p[o00]) + ax * double(p[o01]);
      const double bot = (1.0 - ax) * double(p[o10]) + ax * double(p[o11]);
      o[c] = float((1.0 - ay) * top + ay * bot);
    }
  }
}

SemanticFusion::SemanticFusion(const WeightsFile& w, const std::string& prefix, int seed_c, int sem_c)
    : seed_c_(seed_c), sem_c_(sem_c) {
  in_pad_ = (seed_c + sem_c + 15) / 16 * 16;
  conv_ = load_point_linear(w, prefix + ".conv", prefix + ".bn", seed_c + sem_c, seed_c, true);
}

void SemanticFusion::plan(FusionWork& wk, int n) const {
  wk.x.resize({n, in_pad_});
  wk.x.fill(0.f);
  wk.out.resize({n, conv_.out_padded()});
  wk.out.fill(0.f);
}

void SemanticFusion::run(const float* seed_xyz, int n, const float* seed_feat, int64_t ld,
                         ConstCHW prob, const PinholeK& K, const UprightFrame& frame, FusionWork& wk,
                         int threads, std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  {
    auto t = timer.scope("fusion.sample");
    float* X = wk.x.data();
    for (int i = 0; i < n; ++i) std::memcpy(X + int64_t(i) * in_pad_, seed_feat + i * ld, sizeof(float) * seed_c_);
    sample_semantics(seed_xyz, n, prob, K, frame, X + seed_c_, in_pad_);
  }
  auto t = timer.scope("fusion.mlp", conv_.flops(n) * 1e-9);
  conv_.run_parallel(wk.x.data(), in_pad_, n, wk.out.data(), conv_.out_padded(), threads);
}

}  // namespace mmism
