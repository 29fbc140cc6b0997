#include "backbones/pointnet2_backbone.h"

#include "src/runtime/stage_timer.h"

namespace mmism {

Pointnet2Backbone::Pointnet2Backbone(const WeightsFile& w, const std::string& prefix, int d, int max_points)
    : feature_dim_(d) {
  // (npoint, radius, nsample, in features, mlp) as VoteNet's backbone_module.py.
  SASpec specs[4] = {{2048, 0.2f, 64, d, 64, 64, 128},
                     {1024, 0.4f, 32, 128, 128, 128, 256},
                     {512, 0.8f, 16, 256, 128, 128, 256},
                     {256, 1.2f, 16, 256, 128, 128, 256}};
  for (int k = 0; k < 4; ++k) {
    specs[k].max_points = k == 0 ? max_points : specs[k - 1].npoint;
    sa_[k] = SetAbstraction(w, prefix + ".sa" + std::to_string(k + 1), specs[k], "backbone_pc.sa" + std::to_string(k + 1));
  }
  // fp1: known sa4 -> unknown sa3; fp2: known sa3 (with the fp1 features) -> unknown sa2.
  fp_[0] = FeaturePropagation(w, prefix + ".fp1", FPSpec{256, 256, 256, 256, specs[2].npoint, specs[3].npoint});
  fp_[1] = FeaturePropagation(w, prefix + ".fp2", FPSpec{256, 256, 256, 256, specs[1].npoint, specs[2].npoint});
}

void Pointnet2Backbone::plan(Work& wk, int max_threads) const {
  for (int k = 0; k < 4; ++k) sa_[k].plan(wk.sa[k], max_threads);
  for (int k = 0; k < 2; ++k) fp_[k].plan(wk.fp[k]);
}

double Pointnet2Backbone::gflop() const {
  double g = 0;
  for (const SetAbstraction& s : sa_) g += s.gflop();
  for (const FeaturePropagation& f : fp_) g += f.gflop();
  return g;
}

Pointnet2Backbone::SaInput Pointnet2Backbone::sa_input(int k, const float* points, int n,
                                                        const Work& wk) const {
  if (k == 0) {
    const int dim = 3 + feature_dim_;
    return {points, dim, n, points + 3, dim};
  }
  const SetAbstraction::Work& prev = wk.sa[k - 1];
  return {prev.new_xyz.data(), 3, sa_[k - 1].spec().npoint, prev.pooled.data(), sa_[k - 1].out_ld()};
}

void Pointnet2Backbone::run_sa(int k0, int k1, const float* points, int n, Work& wk, int threads,
                               std::vector<StageTime>* timings, bool k0_sampled) const {
  for (int k = k0; k < k1; ++k) {
    const SaInput in = sa_input(k, points, n, wk);
    if (k == k0 && k0_sampled)
      sa_[k].run_grouping(in.xyz, in.xs, in.n, in.feat, in.ldf, wk.sa[k], threads, timings);
    else
      sa_[k].run(in.xyz, in.xs, in.n, in.feat, in.ldf, wk.sa[k], threads, timings);
  }
}

void Pointnet2Backbone::run_sa_sampling(int k, const float* points, int n, Work& wk, bool ball_query,
                                        std::vector<StageTime>* timings) const {
  const SaInput in = sa_input(k, points, n, wk);
  sa_[k].run_sampling(in.xyz, in.xs, in.n, wk.sa[k], ball_query, timings);
}

void Pointnet2Backbone::run_fp1(Work& wk, int threads, std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  auto t = timer.scope("backbone_pc.fp1", fp_[0].gflop());
  fp_[0].run(wk.sa[2].new_xyz.data(), wk.sa[3].new_xyz.data(), wk.sa[2].pooled.data(), sa_[2].out_ld(),
             wk.sa[3].pooled.data(), sa_[3].out_ld(), wk.fp[0], threads);
}

void Pointnet2Backbone::fp2_prepare(Work& wk) const { fp_[1].prepare(wk.sa[2].new_xyz.data(), wk.fp[1]); }

void Pointnet2Backbone::fp2_rows(Work& wk, int r0, int r1, double* ms) const {
  fp_[1].run_rows(wk.sa[1].new_xyz.data(), wk.sa[1].pooled.data(), sa_[1].out_ld(), wk.fp[0].out.data(),
                  fp_[0].out_ld(), wk.fp[1], r0, r1, ms);
}

void Pointnet2Backbone::run(const float* points, int n, Work& wk, int threads,
                            std::vector<StageTime>* timings) const {
  run_sa(0, 4, points, n, wk, threads, timings);
  run_fp1(wk, threads, timings);
  StageTimer timer(timings);
  auto t = timer.scope("backbone_pc.fp2", fp_[1].gflop());
  fp_[1].run(wk.sa[1].new_xyz.data(), wk.sa[2].new_xyz.data(), wk.sa[1].pooled.data(), sa_[1].out_ld(),
             wk.fp[0].out.data(), fp_[0].out_ld(), wk.fp[1], threads);
}

}  // namespace mmism
