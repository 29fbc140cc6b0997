// VoteNet's VotingModule (vote_factor 1) and the L2 normalisation after it (docs/model.md
// §8.7, voting.py): conv1/bn1/ReLU, conv2/bn2/ReLU, conv3 -> 3 + C channels; vote_xyz = seed +
// offset, vote_feat = (seed_feat + residual) / ||.||_2 over channels (no epsilon).
#pragma once
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct VoteWork {
  Tensor h1, h2, net;  // n x pads
  Tensor xyz;          // n x 3
  Tensor feat;         // n x c (point-major, stride feat_ld)
};

class VotingModule {
 public:
  VotingModule() = default;
  VotingModule(const WeightsFile& w, const std::string& prefix, int c);
  int c() const { return c_; }
  int feat_ld() const { return c_; }
  void plan(VoteWork& work, int n) const;
  double flops(int rows) const { return l1_.flops(rows) + l2_.flops(rows) + l3_.flops(rows); }
  // Rows [r0, r1) only (disjoint ranges may run concurrently); ms (optional) += time.
  void run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, VoteWork& work, int r0,
                int r1, double* ms) const;
  void run(const float* seed_xyz, int n, const float* seed_feat, int64_t ld, VoteWork& work,
           int threads, std::vector<StageTime>* timings) const;

 private:
  int c_ = 0;
  PointLinear l1_, l2_, l3_;
};

}  // namespace mmism
