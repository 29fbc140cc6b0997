// VoteNet's Pointnet2Backbone (docs/model.md §8.5): sa1..sa4, fp1 (sa4 -> sa3), fp2
// (sa3 -> sa2). Seeds = sa2 points with the fp2 features. Keys under `backbone_pc.`.
#pragma once
#include <string>
#include <vector>

#include "backbones/pointnet2_fp.h"
#include "backbones/pointnet2_sa.h"

namespace mmism {

struct BackboneWork {
  SAWork sa[4];
  FPWork fp[2];
  int max_points = 0, threads = 1;
};

class Pointnet2Backbone {
 public:
  Pointnet2Backbone() = default;
  // feature_dim d: per-point features after xyz (colour 3 + height 1 by default).
  Pointnet2Backbone(const WeightsFile& w, const std::string& prefix, int feature_dim);

  int feature_dim() const { return feature_dim_; }
  const SetAbstraction& sa(int k) const { return sa_[k]; }
  const FeaturePropagation& fp(int k) const { return fp_[k]; }
  void plan(BackboneWork& work, int max_points, int threads) const;
  // points: n x (3 + d) row-major. Re-plans (allocates) only when n exceeds the plan.
  void run(const float* points, int n, BackboneWork& work, int threads,
           std::vector<StageTime>* timings) const;

  // The same in pieces, for callers that chain fp2 row by row with later per-seed stages:
  // SA1-4 and fp1, then fp2_prepare() and fp2_rows() for disjoint seed ranges (any thread).
  void run_to_fp1(const float* points, int n, BackboneWork& work, int threads,
                  std::vector<StageTime>* timings) const;
  void fp2_prepare(BackboneWork& work) const;
  void fp2_rows(BackboneWork& work, int r0, int r1, double* ms) const;

  // Seeds of the last run: xyz (num_seeds x 3) and features (num_seeds x seed_ld).
  static const float* seed_xyz(const BackboneWork& w) { return w.sa[1].new_xyz.data(); }
  static const float* seed_features(const BackboneWork& w) { return w.fp[1].out.data(); }
  int num_seeds() const { return sa_[1].spec().npoint; }
  int seed_c() const { return fp_[1].out_c(); }
  int seed_ld() const { return fp_[1].out_ld(); }

 private:
  int feature_dim_ = 0;
  SetAbstraction sa_[4];
  FeaturePropagation fp_[2];
};

}  // namespace mmism
