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

struct ProposalWork {
  SAWork agg;
  Tensor h1, h2, scores;  // P x pads; scores row stride scores_ld
};

class ProposalModule {
 public:
  ProposalModule() = default;
  ProposalModule(const WeightsFile& w, const std::string& prefix, int seed_c, int num_proposal,
                 int num_channels);
  int num_proposal() const { return agg_.spec().npoint; }
  int num_channels() const { return l3_.out(); }
  int scores_ld() const { return l3_.out_padded(); }
  void plan(ProposalWork& work, int num_votes, int threads) const;
  // vote_feat: n x seed_c point-major. Aggregated xyz / inds in work.agg, scores in work.scores.
  void run(const float* vote_xyz, int n, const float* vote_feat, int64_t ld, ProposalWork& work,
           int threads, std::vector<StageTime>* timings) const;

 private:
  SetAbstraction agg_;
  PointLinear l1_, l2_, l3_;
};

}  // namespace mmism
