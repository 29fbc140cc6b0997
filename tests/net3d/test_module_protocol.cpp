// The 3D modules' protocol (CONTRIBUTING.md, "Adding a layer"): the modules composed by hand
// with their whole-run run() give the detector's tensors (which chains them row block by row
// block); per-thread slots are sized by plan(), and run() with more threads than planned is
// clamped to them (same result, no overrun); any split of run() into run_front() and
// run_rest() gives the same bits; the GFLOP the stage timer reports are the shape arithmetic of docs/model.md §8.5-8.8
// (2 * rows * in * out per shared-MLP layer), written out here independently of the modules.
#include <gtest/gtest.h>

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "backbones/pointnet2_backbone.h"
#include "heads/fusion_semantic.h"
#include "heads/proposal_decode.h"
#include "heads/proposal_module.h"
#include "heads/vote_module.h"
#include "tests/net3d/room_input.h"

namespace mmism {
namespace {

std::vector<std::string> stage_names() {
  std::vector<std::string> names = {"det.points", "backbone_pc.fp2_features", "fusion.features",
                                    "vgen.vote_xyz", "vgen.vote_features", "pnet.scores",
                                    "pnet.aggregated_xyz", "pnet.aggregated_inds", "det.proposal_boxes",
                                    "det.proposal_counts", "det.boxes"};
  for (int k = 1; k <= 4; ++k)
    for (const char* part : {"_xyz", "_inds", "_features"})
      names.push_back("backbone_pc.sa" + std::to_string(k) + part);
  return names;
}

std::map<std::string, std::vector<float>> stages_of(const Detector3DState& state) {
  std::map<std::string, std::vector<float>> out;
  for (const std::string& name : stage_names()) {
    const Tensor* t = Detector3D::stage(state, name);
    if (!t) throw std::runtime_error("no stage tensor " + name);
    out[name].assign(t->data(), t->data() + t->numel());
  }
  return out;
}

std::map<std::string, std::vector<float>> run_stages(const Detector3D& det, Detector3DState& state,
                                                     const Det3DInput& in, int threads) {
  det.run(in, state, threads, nullptr);
  return stages_of(state);
}

// rows x cols of a point-major buffer with row stride ld.
std::vector<float> rows_of(const float* p, int rows, int cols, int64_t ld) {
  std::vector<float> out;
  for (int r = 0; r < rows; ++r) out.insert(out.end(), p + r * ld, p + r * ld + cols);
  return out;
}

TEST(Det3dProtocol, ModulesComposedByHandGiveTheDetectorsTensors) {
  const test::RoomInput room;
  const Config& cfg = room.cfg;
  ASSERT_TRUE(cfg.semantic_fusion);
  const Detector3D det(room.weights, cfg);
  auto state = det.make_state(2);
  const Det3DInput in = room.input();
  det.run(in, *state, 2, nullptr);
  const Tensor& points = *Detector3D::stage(*state, "det.points");
  const int n = int(points.dim(0)), threads = 2;

  const Pointnet2Backbone bb(room.weights, "backbone_pc", cfg.point_feature_dim(), cfg.num_points);
  const int S = bb.num_seeds(), C = bb.seed_c();
  const SemanticFusion fusion(room.weights, "fusion", C, in.seg_prob.c, S);
  const VotingModule vgen(room.weights, "vgen", C, S);
  const int channels = proposal_channels(cfg.num_heading_bin, int(cfg.det_mean_sizes.size()),
                                         int(cfg.det_class_names.size()));
  const ProposalModule pnet(room.weights, "pnet", C, cfg.num_proposal, channels, S);
  Pointnet2Backbone::Work bw;
  SemanticFusion::Work fw;
  VotingModule::Work vw;
  ProposalModule::Work pw;
  bb.plan(bw, threads);
  fusion.plan(fw);
  vgen.plan(vw);
  pnet.plan(pw, threads);

  bb.run(points.data(), n, bw, threads, nullptr);
  const float* seed_xyz = Pointnet2Backbone::seed_xyz(bw);
  const PinholeK K{in.fx, in.fy, in.cx, in.cy};
  fusion.run(seed_xyz, Pointnet2Backbone::seed_features(bw), bb.seed_ld(), in.seg_prob, K,
             UprightFrame::from_pose(in.has_pose, in.pose), fw, threads);
  vgen.run(seed_xyz, fw.out.data(), fusion.out_ld(), vw, threads);
  pnet.run(vw.xyz.data(), vw.feat.data(), vgen.feat_ld(), pw, threads, nullptr);

  const Tensor& votes = *Detector3D::stage(*state, "vgen.vote_xyz");
  EXPECT_EQ(rows_of(vw.xyz.data(), S, 3, 3), std::vector<float>(votes.data(), votes.data() + votes.numel()));
  const Tensor& scores = *Detector3D::stage(*state, "pnet.scores");
  EXPECT_EQ(rows_of(pw.scores.data(), pnet.num_proposal(), channels, pnet.scores_ld()),
            std::vector<float>(scores.data(), scores.data() + scores.numel()));
}

TEST(Det3dProtocol, MoreThreadsThanPlannedAreClamped) {
  const test::RoomInput room;
  const Detector3D det(room.weights, room.cfg);
  const Det3DInput in = room.input();
  auto one = det.make_state(1), two = det.make_state(2);
  const auto ref = run_stages(det, *one, in, 1);
  EXPECT_EQ(run_stages(det, *one, in, 4), ref) << "planned 1, run with 4";
  EXPECT_EQ(run_stages(det, *two, in, 2), ref) << "planned 2, run with 2";
  EXPECT_EQ(run_stages(det, *two, in, 3), ref) << "planned 2, run with 3";
}

TEST(Det3dProtocol, BackboneClampsThreadsToItsPlan) {
  // Below the detector's own clamp: the module alone, planned for 1 thread, run with 4.
  const test::RoomInput room;
  const Detector3D det(room.weights, room.cfg);
  auto state = det.make_state(1);
  det.run(room.input(), *state, 1, nullptr);
  const Tensor& points = *Detector3D::stage(*state, "det.points");
  const int n = int(points.dim(0));
  const Pointnet2Backbone bb(room.weights, "backbone_pc", room.cfg.point_feature_dim(), n);
  Pointnet2Backbone::Work w1, w2;
  bb.plan(w1, 1);
  bb.plan(w2, 2);
  bb.run(points.data(), n, w1, 4, nullptr);
  bb.run(points.data(), n, w2, 2, nullptr);
  const int64_t seeds = int64_t(bb.num_seeds()) * bb.seed_ld();
  const float* f1 = Pointnet2Backbone::seed_features(w1);
  const float* f2 = Pointnet2Backbone::seed_features(w2);
  EXPECT_EQ(std::vector<float>(f1, f1 + seeds), std::vector<float>(f2, f2 + seeds));
  EXPECT_EQ(w1.sa[0].thread_ms.size(), 1u);
  EXPECT_EQ(w2.sa[0].thread_ms.size(), 2u);
}

TEST(Det3dProtocol, EverySplitOfTheFrontGivesTheSameBits) {
  // run_front() on one thread (beside other work in model.cpp) then run_rest() on the team:
  // whole SA layers, the next layer's FPS and grid, with or without its ball query.
  const test::RoomInput room;
  const Detector3D det(room.weights, room.cfg);
  const Det3DInput in = room.input();
  auto state = det.make_state(2);
  const auto ref = run_stages(det, *state, in, 1);
  const Det3DFront fronts[] = {{0, true, false}, {0, true, true}, {1, false, false}, {4, true, true}};
  for (const Det3DFront& f : fronts)
    for (int threads : {1, 2}) {
      std::vector<StageTime> timings;
      det.run_front(in, *state, f, 1, &timings);
      det.run_rest(in, *state, threads, &timings);
      EXPECT_EQ(stages_of(*state), ref) << f.sa_layers << " " << f.sample_next << f.ball_query << " " << threads;
      int sampled = 0;
      for (const StageTime& t : timings) sampled += t.name.rfind("sa", 0) == 0 && t.name.find(".sampling") != std::string::npos;
      EXPECT_EQ(sampled, f.sample_next && f.sa_layers < 4 ? 1 : 0);
    }
  // A sampled front whose rest never ran (e.g. an aborted frame) leaves nothing for the next.
  det.run_front(in, *state, {0, true, true}, 1, nullptr);
  EXPECT_EQ(run_stages(det, *state, in, 2), ref);
}

TEST(Det3dProtocol, GroupingWithoutSamplingIsAnError) {
  const test::RoomInput room;
  const Pointnet2Backbone bb(room.weights, "backbone_pc", room.cfg.point_feature_dim(), 64);
  Pointnet2Backbone::Work w;
  bb.plan(w, 1);
  std::vector<float> points(64 * (3 + bb.feature_dim()), 0.5f);
  EXPECT_THROW(bb.run_sa(0, 1, points.data(), 64, w, 1, nullptr, true), std::logic_error);
}

// 2 * rows * (in * out) summed over the layers of a shared MLP.
double mlp_gflop(double rows, const std::vector<int>& widths) {
  double f = 0;
  for (size_t i = 0; i + 1 < widths.size(); ++i) f += 2.0 * rows * widths[i] * widths[i + 1];
  return f * 1e-9;
}

// SA: layer 1's feature part once per input point, layers 2-3 per (centre, slot).
double sa_gflop(int n_in, int in_features, int npoint, int nsample, int c1, int c2, int c3) {
  return mlp_gflop(n_in, {in_features, c1}) + mlp_gflop(double(npoint) * nsample, {c1, c2, c3});
}

TEST(Det3dProtocol, StageGflopAreTheShapeArithmetic) {
  const test::RoomInput room;
  ASSERT_TRUE(room.cfg.semantic_fusion);
  const Detector3D det(room.weights, room.cfg);
  auto state = det.make_state(2);
  std::vector<StageTime> times;
  det.run(room.input(), *state, 2, &times);
  std::map<std::string, double> got;
  for (const StageTime& t : times) got[t.name] = t.gflop;
  const int N = room.cfg.num_points, d = room.cfg.point_feature_dim();
  const int classes = 150, channels = int(Detector3D::stage(*state, "pnet.scores")->dim(1));
  const double fp2 = mlp_gflop(1024, {512, 256, 256});
  const double heads = mlp_gflop(1024, {256 + classes, 256}) + mlp_gflop(1024, {256, 256, 256, 259});
  const std::map<std::string, double> want = {
      {"backbone_pc.sa1", sa_gflop(N, d, 2048, 64, 64, 64, 128)},
      {"backbone_pc.sa2", sa_gflop(2048, 128, 1024, 32, 128, 128, 256)},
      {"backbone_pc.sa3", sa_gflop(1024, 256, 512, 16, 128, 128, 256)},
      {"backbone_pc.sa4", sa_gflop(512, 256, 256, 16, 128, 128, 256)},
      {"backbone_pc.fp1", mlp_gflop(512, {512, 256, 256})},
      {"fp2+fusion+vgen", fp2 + heads},
      {"fp2 cpu", fp2},
      {"fusion+vgen cpu", heads},
      {"pnet.agg", sa_gflop(1024, 256, 256, 16, 128, 128, 128)},
      {"pnet.mlp", mlp_gflop(256, {128, 128, 128, channels})},
  };
  for (const auto& [name, gf] : want) {
    ASSERT_TRUE(got.count(name)) << name;
    EXPECT_NEAR(got[name], gf, 1e-12 * gf) << name;
  }
}

}  // namespace
}  // namespace mmism
