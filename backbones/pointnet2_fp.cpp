#include "backbones/pointnet2_fp.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "src/kernels/point_common.h"
#include "src/kernels/three_nn.h"
#include "src/layers/load_layers.h"
#include "src/runtime/stage_timer.h"

namespace mmism {

FeaturePropagation::FeaturePropagation(const WeightsFile& w, const std::string& prefix, int known_c,
                                       int unknown_c, int c1, int c2)
    : known_c_(known_c), unknown_c_(unknown_c) {
  const int in = known_c + unknown_c;
  in_pad_ = pointops::round_up(in, pointops::kLanes);
  l1_ = load_point_linear(w, prefix + ".mlp.layer0.conv", Bias::No, prefix + ".mlp.layer0.bn.bn", in, c1, true);
  l2_ = load_point_linear(w, prefix + ".mlp.layer1.conv", Bias::No, prefix + ".mlp.layer1.bn.bn", c1, c2, true);
}

void FeaturePropagation::plan(FPWork& wk, int n, int m) const {
  wk.idx.assign(size_t(n) * 3, 0);
  wk.dist.assign(size_t(n) * 3, 0.f);
  wk.weight.assign(size_t(n) * 3, 0.f);
  wk.x.resize({n, in_pad_});
  wk.x.fill(0.f);
  wk.h.resize({n, l1_.out_padded()});
  wk.h.fill(0.f);
  wk.out.resize({n, l2_.out_padded()});
  wk.out.fill(0.f);
  wk.nn_scratch.resize({int64_t(three_nn_scratch_floats(m))});
  wk.nn_scratch.fill(0.f);
}

namespace {
double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void FeaturePropagation::prepare(const float* known_xyz, int m, FPWork& wk) const {
  three_nn_prepare(known_xyz, 3, m, wk.nn_scratch.data());
}

void FeaturePropagation::run_rows(const float* unknown_xyz, int m, const float* unknown_feat,
                                  int64_t ldu, const float* known_feat, int64_t ldk, FPWork& wk, int r0,
                                  int r1, double* ms) const {
  if (r1 <= r0) return;
  const double t0 = now_ms();
  three_nn_rows(unknown_xyz, 3, r0, r1, m, wk.nn_scratch.data(), wk.idx.data(), wk.dist.data());
  interpolation_weights(wk.dist.data() + 3 * r0, r1 - r0, wk.weight.data() + 3 * r0);
  float* X = wk.x.data() + int64_t(r0) * in_pad_;
  three_interpolate(known_feat, ldk, known_c_, wk.idx.data() + 3 * r0, wk.weight.data() + 3 * r0, r1 - r0, X,
                    in_pad_, 1);
  for (int j = r0; j < r1; ++j)
    std::memcpy(wk.x.data() + int64_t(j) * in_pad_ + known_c_, unknown_feat + j * ldu, sizeof(float) * unknown_c_);
  const double t1 = now_ms();
  const int64_t ldh = l1_.out_padded(), ldo = l2_.out_padded();
  l1_.run(X, in_pad_, r1 - r0, wk.h.data() + r0 * ldh, ldh);
  l2_.run(wk.h.data() + r0 * ldh, ldh, r1 - r0, wk.out.data() + r0 * ldo, ldo);
  if (ms) ms[0] += t1 - t0, ms[1] += now_ms() - t1;
}

void FeaturePropagation::run(const float* unknown_xyz, int n, const float* known_xyz, int m,
                             const float* unknown_feat, int64_t ldu, const float* known_feat,
                             int64_t ldk, FPWork& wk, int threads, const std::string& name,
                             std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  auto t = timer.scope(name, flops(n) * 1e-9);
  prepare(known_xyz, m, wk);
  const int nt = std::max(1, std::min(threads, n / 64));
  kern::parallel(nt, [&](int i, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n / 8 + team - 1) / team * 8;  // whole 8-row tiles per thread
    run_rows(unknown_xyz, m, unknown_feat, ldu, known_feat, ldk, wk, std::min(n, i * per),
             std::min(n, (i + 1) * per), nullptr);
  });
}

}  // namespace mmism
