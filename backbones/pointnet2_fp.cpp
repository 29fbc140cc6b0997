#include "backbones/pointnet2_fp.h"

#include <algorithm>
#include <chrono>

#include "src/kernels/point_common.h"
#include "src/kernels/three_nn.h"
#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {

FeaturePropagation::FeaturePropagation(const WeightsFile& w, const std::string& prefix, const FPSpec& spec)
    : spec_(spec) {
  const int in = spec.known_c + spec.unknown_c;
  // Only the interpolated part is stored: the MLP's first layer reads the unknown points' own
  // features where they are (PointLinear::run_concat), no copy next to it.
  in_pad_ = pointops::round_up(spec.known_c, pointops::kLanes);
  const std::string m = prefix + ".mlp.layer";
  l1_ = load_point_linear(w, m + "0.conv", Bias::No, m + "0.bn.bn", in, spec.c1, true);
  l2_ = load_point_linear(w, m + "1.conv", Bias::No, m + "1.bn.bn", spec.c1, spec.c2, true);
}

void FeaturePropagation::plan(Work& wk) const {
  const int n = spec_.num_unknown, m = spec_.num_known;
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

void FeaturePropagation::prepare(const float* known_xyz, Work& wk) const {
  three_nn_prepare(known_xyz, 3, spec_.num_known, wk.nn_scratch.data());
}

void FeaturePropagation::run_rows(const float* unknown_xyz, const float* unknown_feat, int64_t ldu,
                                  const float* known_feat, int64_t ldk, Work& wk, int r0, int r1,
                                  double* ms) const {
  if (r1 <= r0) return;
  const int m = spec_.num_known, known_c = spec_.known_c;
  const double t0 = now_ms();
  three_nn_rows(unknown_xyz, 3, r0, r1, m, wk.nn_scratch.data(), wk.idx.data(), wk.dist.data());
  interpolation_weights(wk.dist.data() + 3 * r0, r1 - r0, wk.weight.data() + 3 * r0);
  float* X = wk.x.data() + int64_t(r0) * in_pad_;
  three_interpolate(known_feat, ldk, known_c, wk.idx.data() + 3 * r0, wk.weight.data() + 3 * r0, r1 - r0, X,
                    in_pad_, 1);
  const double t1 = now_ms();
  const int64_t ldh = l1_.out_padded(), ldo = l2_.out_padded();
  // [interpolated || own] as one row, the own features read in place.
  l1_.run_concat(X, in_pad_, known_c, unknown_feat + r0 * ldu, ldu, r1 - r0, wk.h.data() + r0 * ldh, ldh);
  l2_.run(wk.h.data() + r0 * ldh, ldh, r1 - r0, wk.out.data() + r0 * ldo, ldo);
  if (ms) ms[0] += t1 - t0, ms[1] += now_ms() - t1;
}

void FeaturePropagation::run(const float* unknown_xyz, const float* known_xyz, const float* unknown_feat,
                             int64_t ldu, const float* known_feat, int64_t ldk, Work& wk,
                             int threads) const {
  const int n = spec_.num_unknown;
  prepare(known_xyz, wk);
  const int nt = std::max(1, std::min(threads, n / 64));
  kern::parallel(nt, [&](int i, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n / 8 + team - 1) / team * 8;  // whole 8-row tiles per thread
    run_rows(unknown_xyz, unknown_feat, ldu, known_feat, ldk, wk, std::min(n, i * per),
             std::min(n, (i + 1) * per), nullptr);
  });
}

}  // namespace mmism
