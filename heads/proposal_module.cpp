#include "heads/proposal_module.h"

#include "src/layers/load_layers.h"
#include "src/runtime/stage_timer.h"

namespace mmism {

ProposalModule::ProposalModule(const WeightsFile& w, const std::string& p, int seed_c,
                               int num_proposal, int num_channels, int num_votes) {
  agg_ = SetAbstraction(w, p + ".vote_aggregation",
                        SASpec{num_proposal, 0.3f, 16, seed_c, 128, 128, 128, num_votes}, "pnet.agg");
  l1_ = load_point_linear(w, p + ".conv1", Bias::Yes, p + ".bn1", 128, 128, true);
  l2_ = load_point_linear(w, p + ".conv2", Bias::Yes, p + ".bn2", 128, 128, true);
  l3_ = load_point_linear(w, p + ".conv3", Bias::Yes, "", 128, num_channels, false);
}

void ProposalModule::plan(Work& wk, int max_threads) const {
  agg_.plan(wk.agg, max_threads);
  const int P = num_proposal();
  wk.h1.resize({P, l1_.out_padded()});
  wk.h2.resize({P, l2_.out_padded()});
  wk.scores.resize({P, l3_.out_padded()});
  for (Tensor* t : {&wk.h1, &wk.h2, &wk.scores}) t->fill(0.f);
}

double ProposalModule::mlp_gflop() const {
  const int P = num_proposal();
  return (l1_.flops(P) + l2_.flops(P) + l3_.flops(P)) * 1e-9;
}

void ProposalModule::run(const float* vote_xyz, const float* vote_feat, int64_t ld, Work& wk, int threads,
                         std::vector<StageTime>* timings) const {
  run_aggregation(vote_xyz, vote_feat, ld, wk, threads, timings);
  run_mlp(wk, timings);
}

void ProposalModule::run_aggregation(const float* vote_xyz, const float* vote_feat, int64_t ld, Work& wk,
                                     int threads, std::vector<StageTime>* timings) const {
  agg_.run(vote_xyz, 3, agg_.spec().max_points, vote_feat, ld, wk.agg, threads, timings);
}

void ProposalModule::run_mlp(Work& wk, std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  const int P = num_proposal();
  auto t = timer.scope("pnet.mlp", mlp_gflop());
  // ~25 MFLOP: one thread beats a thread team here.
  const int64_t ld0 = agg_.out_ld(), ld1 = l1_.out_padded(), ld2 = l2_.out_padded();
  l1_.run(wk.agg.pooled.data(), ld0, P, wk.h1.data(), ld1);
  l2_.run(wk.h1.data(), ld1, P, wk.h2.data(), ld2);
  l3_.run(wk.h2.data(), ld2, P, wk.scores.data(), l3_.out_padded());
}

}  // namespace mmism
