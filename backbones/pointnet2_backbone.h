// VoteNet's Pointnet2Backbone (docs/model.md §8.5): sa1..sa4, fp1 (sa4 -> sa3), fp2
// (sa3 -> sa2). Seeds = sa2 points with the fp2 features. Keys under `backbone_pc.`.
#pragma once
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "backbones/pointnet2_fp.h"
#include "backbones/pointnet2_sa.h"

namespace mmism {

// Module protocol as SetAbstraction (pointnet2_sa.h): max_points input points at construction
// (more re-plan sa1 once), plan(Work&, max_threads) for the per-thread slots of the SA layers,
// the Work owns all buffers.
class Pointnet2Backbone {
 public:
  struct Work {
    SetAbstraction::Work sa[4];
    FeaturePropagation::Work fp[2];
  };

  Pointnet2Backbone() = default;
  // feature_dim d: per-point features after xyz (colour 3 + height 1 by default); max_points:
  // input points planned for. Throws WeightsError naming a missing or mis-shaped tensor.
  Pointnet2Backbone(const WeightsFile& w, const std::string& prefix, int feature_dim, int max_points);

  int feature_dim() const { return feature_dim_; }
  const SetAbstraction& sa(int k) const { return sa_[k]; }
  const FeaturePropagation& fp(int k) const { return fp_[k]; }
  void plan(Work& work, int max_threads) const;
  double gflop() const;  // sa1..sa4 (at max_points input points), fp1, fp2
  // points: n x (3 + d) row-major. Timings: sa1..sa4 (SetAbstraction::run), backbone_pc.fp1,
  // backbone_pc.fp2.
  void run(const float* points, int n, Work& work, int threads, std::vector<StageTime>* timings) const;

  // The same in pieces, for callers that run the first SA layers beside other work or chain
  // fp2 row by row with later per-seed stages: SA layers [k0, k1) (sa1 reads `points`, n rows;
  // the others the layer before), run_fp1(), then fp2_prepare() and fp2_rows() for disjoint
  // seed ranges (any thread).
  // With k0_sampled, layer k0's sequential start ran already (run_sa_sampling() of this input)
  // and only its rest runs (SetAbstraction::run_grouping).
  void run_sa(int k0, int k1, const float* points, int n, Work& work, int threads,
              std::vector<StageTime>* timings, bool k0_sampled = false) const;
  // The sequential start of SA layer k on the calling thread alone (SetAbstraction::
  // run_sampling, with `ball_query` the ball query too), for a later run_sa(k, ..., true).
  void run_sa_sampling(int k, const float* points, int n, Work& work, bool ball_query,
                       std::vector<StageTime>* timings) const;
  void run_fp1(Work& work, int threads, std::vector<StageTime>* timings) const;
  void fp2_prepare(Work& work) const;
  void fp2_rows(Work& work, int r0, int r1, double* ms) const;

  // Seeds of the last run: xyz (num_seeds x 3) and features (num_seeds x seed_ld).
  static const float* seed_xyz(const Work& w) { return w.sa[1].new_xyz.data(); }
  static const float* seed_features(const Work& w) { return w.fp[1].out.data(); }
  int num_seeds() const { return sa_[1].spec().npoint; }
  int seed_c() const { return fp_[1].out_c(); }
  int seed_ld() const { return fp_[1].out_ld(); }

 private:
  // Layer k's input: points (n rows of 3 + d) for sa1, else the layer before's output.
  struct SaInput {
    const float* xyz;
    int xs, n;
    const float* feat;
    int64_t ldf;
  };
  SaInput sa_input(int k, const float* points, int n, const Work& work) const;
  int feature_dim_ = 0;
  SetAbstraction sa_[4];
  FeaturePropagation fp_[2];
};

}  // namespace mmism
