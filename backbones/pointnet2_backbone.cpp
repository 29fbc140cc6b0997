#include "backbones/pointnet2_backbone.h"

namespace mmism {

Pointnet2Backbone::Pointnet2Backbone(const WeightsFile& w, const std::string& prefix, int d)
    : feature_dim_(d) {
  // (npoint, radius, nsample, in features, mlp) as VoteNet's backbone_module.py.
  const SASpec specs[4] = {{2048, 0.2f, 64, d, 64, 64, 128},
                           {1024, 0.4f, 32, 128, 128, 128, 256},
                           {512, 0.8f, 16, 256, 128, 128, 256},
                           {256, 1.2f, 16, 256, 128, 128, 256}};
  for (int k = 0; k < 4; ++k)
    sa_[k] = SetAbstraction(w, prefix + ".sa" + std::to_string(k + 1), specs[k], "backbone_pc.sa" + std::to_string(k + 1));
  fp_[0] = FeaturePropagation(w, prefix + ".fp1", 256, 256, 256, 256);
  fp_[1] = FeaturePropagation(w, prefix + ".fp2", 256, 256, 256, 256);
}

void Pointnet2Backbone::plan(BackboneWork& wk, int max_points, int threads) const {
  wk.max_points = max_points;
  wk.threads = threads;
  int n = max_points;
  for (int k = 0; k < 4; ++k) {
    sa_[k].plan(wk.sa[k], n, threads);
    n = sa_[k].spec().npoint;
  }
  fp_[0].plan(wk.fp[0], sa_[2].spec().npoint, sa_[3].spec().npoint);
  fp_[1].plan(wk.fp[1], sa_[1].spec().npoint, sa_[2].spec().npoint);
}

void Pointnet2Backbone::run_to_fp1(const float* points, int n, BackboneWork& wk, int threads,
                                   std::vector<StageTime>* timings) const {
  if (n > wk.max_points) plan(wk, n, wk.threads);
  const int dim = 3 + feature_dim_;
  sa_[0].run(points, dim, n, points + 3, dim, wk.sa[0], threads, timings);
  for (int k = 1; k < 4; ++k) {
    const SAWork& prev = wk.sa[k - 1];
    sa_[k].run(prev.new_xyz.data(), 3, sa_[k - 1].spec().npoint, prev.pooled.data(),
               sa_[k - 1].out_ld(), wk.sa[k], threads, timings);
  }
  // fp1: known sa4 -> unknown sa3.
  fp_[0].run(wk.sa[2].new_xyz.data(), sa_[2].spec().npoint, wk.sa[3].new_xyz.data(),
             sa_[3].spec().npoint, wk.sa[2].pooled.data(), sa_[2].out_ld(), wk.sa[3].pooled.data(),
             sa_[3].out_ld(), wk.fp[0], threads, "backbone_pc.fp1", timings);
}

void Pointnet2Backbone::fp2_prepare(BackboneWork& wk) const {
  fp_[1].prepare(wk.sa[2].new_xyz.data(), sa_[2].spec().npoint, wk.fp[1]);
}

void Pointnet2Backbone::fp2_rows(BackboneWork& wk, int r0, int r1, double* ms) const {
  // fp2: known = sa3 points with the fp1 features -> unknown = sa2 points (the seeds).
  fp_[1].run_rows(wk.sa[1].new_xyz.data(), sa_[2].spec().npoint, wk.sa[1].pooled.data(), sa_[1].out_ld(),
                  wk.fp[0].out.data(), fp_[0].out_ld(), wk.fp[1], r0, r1, ms);
}

void Pointnet2Backbone::run(const float* points, int n, BackboneWork& wk, int threads,
                            std::vector<StageTime>* timings) const {
  run_to_fp1(points, n, wk, threads, timings);
  fp_[1].run(wk.sa[1].new_xyz.data(), sa_[1].spec().npoint, wk.sa[2].new_xyz.data(),
             sa_[2].spec().npoint, wk.sa[1].pooled.data(), sa_[1].out_ld(), wk.fp[0].out.data(),
             fp_[0].out_ld(), wk.fp[1], threads, "backbone_pc.fp2", timings);
}

}  // namespace mmism
