// VoteNet's VotingModule (vote_factor 1) and the L2 normalisation after it (docs/model.md
// §8.7, voting.py): conv1/bn1/ReLU, conv2/bn2/ReLU, conv3 -> 3 + C channels; vote_xyz = seed +
// offset, vote_feat = (seed_feat + residual) / ||.||_2 over channels (no epsilon).
#pragma once
#include <string>
#include <vector>

#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

// Module protocol (CONTRIBUTING.md, "Adding a layer"), as the 2D modules: the seed count is a
// shape fixed at construction, plan(Work&) sizes everything, and the Work holds nothing per
// thread (threads split the seeds), so plan() takes no thread count. The Work owns all its
// buffers (no caller scratch). Timed by the caller with gflop() (Detector3D times it inside
// "fp2+fusion+vgen").
class VotingModule {
 public:
  struct Work {
    Tensor h1, h2, net;  // num_seeds x pads
    Tensor xyz;          // num_seeds x 3
    Tensor feat;         // num_seeds x c (point-major, stride feat_ld)
  };

  VotingModule() = default;
  // c: seed feature channels. Throws WeightsError naming a missing or mis-shaped tensor.
  VotingModule(const WeightsFile& w, const std::string& prefix, int c, int num_seeds);
  int c() const { return c_; }
  int feat_ld() const { return c_; }
  void plan(Work& work) const;
  double gflop() const { return (l1_.flops(n_) + l2_.flops(n_) + l3_.flops(n_)) * 1e-9; }
  // seed_xyz: num_seeds x 3, seed_feat: num_seeds x c point-major (row stride ld). Results in
  // work.xyz / work.feat.
  void run(const float* seed_xyz, const float* seed_feat, int64_t ld, Work& work, int threads) const;
  // Rows [r0, r1) only (disjoint ranges may run concurrently); ms (optional) += time.
  void run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, Work& work, int r0, int r1,
                double* ms) const;

 private:
  int c_ = 0, n_ = 0;
  PointLinear l1_, l2_, l3_;
};

}  // namespace mmism
