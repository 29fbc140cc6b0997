// VoteNet's ProposalModule with vote_fps sampling (docs/model.md §8.8, proposal.py):
// vote_aggregation SA (num_proposal, 0.3, 16, [C, 128, 128, 128]) on the votes, then
// conv1/bn1/ReLU, conv2/bn2/ReLU, conv3 -> 5 + 2*NH + 4*NS + NC channels per proposal.
#pragma once
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "backbones/pointnet2_sa.h"
#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

// Module protocol as SetAbstraction (pointnet2_sa.h), whose Work it holds: the vote count is
// a shape fixed at construction, plan(Work&, max_threads) sizes the aggregation's per-thread
// slots, run() with more threads uses that many; the Work owns all buffers (no caller scratch).
class ProposalModule {
 public:
  struct Work {
    SetAbstraction::Work agg;
    Tensor h1, h2, scores;  // P x pads; scores row stride scores_ld
  };

  ProposalModule() = default;
  // num_votes: points the aggregation samples from. Throws WeightsError naming a missing or
  // mis-shaped tensor.
  ProposalModule(const WeightsFile& w, const std::string& prefix, int seed_c, int num_proposal,
                 int num_channels, int num_votes);
  int num_proposal() const { return agg_.spec().npoint; }
  int num_channels() const { return l3_.out(); }
  int scores_ld() const { return l3_.out_padded(); }
  void plan(Work& work, int max_threads) const;
  double gflop() const { return agg_.gflop() + mlp_gflop(); }
  // vote_xyz: num_votes x 3, vote_feat: num_votes x seed_c point-major (row stride ld).
  // Aggregated xyz / inds in work.agg, scores in work.scores. Timings: pnet.agg
  // (SetAbstraction::run), pnet.mlp.
  void run(const float* vote_xyz, const float* vote_feat, int64_t ld, Work& work, int threads,
           std::vector<StageTime>* timings) const;
  // run() in its two parts: the aggregation (on `threads`), then the MLP (one thread), for a
  // caller with other work for a second thread beside the MLP.
  void run_aggregation(const float* vote_xyz, const float* vote_feat, int64_t ld, Work& work, int threads,
                       std::vector<StageTime>* timings) const;
  void run_mlp(Work& work, std::vector<StageTime>* timings) const;

 private:
  double mlp_gflop() const;
  SetAbstraction agg_;
  PointLinear l1_, l2_, l3_;
};

}  // namespace mmism
