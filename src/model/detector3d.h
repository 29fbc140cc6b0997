// The 3D branch (docs/model.md §8): back-projection, upright frame, sampling and features,
// PointNet++, semantic fusion, VoteNet voting and proposals, decoding and NMS. Immutable after
// construction; per-run buffers live in Detector3DState, planned once and reused.
#pragma once
#include <array>
#include <memory>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/runtime/tensor.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct Det3DInput {
  // Dense predicted depth, 1 x H x W metres (H, W = model input size).
  ConstCHW depth;
  const uint8_t* rgb = nullptr;  // H x W x 3 interleaved, for colour features
  float fx = 0, fy = 0, cx = 0, cy = 0;
  bool has_pose = false;
  std::array<double, 16> pose{};  // camera->world, row-major
  // Softmax of the seg head, 150 x 48 x 64; required when cfg.semantic_fusion.
  ConstCHW seg_prob;
  // Optional override: an (N, 3+d) array in the upright frame (as `det.points`), replacing
  // steps 1-4; depth and rgb are then unused.
  const float* points = nullptr;
  int num_points = 0;
};

// How far Detector3D::run_front() goes after det.sampling: `sa_layers` whole set-abstraction
// layers, then, with sample_next, the next layer's sequential start on the calling thread alone
// (FPS and the ball query's grid; with ball_query its ball query too); run_rest() does the rest.
struct Det3DFront {
  int sa_layers = 0;
  bool sample_next = false;
  bool ball_query = false;
};

class Detector3DState;  // defined in detector3d.cpp

}  // namespace mmism
// Added by G2 (model.cpp): Model's State owns a unique_ptr<Detector3DState> and destroys it where the
// type is incomplete, so the deleter is declared here and defined out of line in detector3d.cpp:
//   void std::default_delete<mmism::Detector3DState>::operator()(mmism::Detector3DState* p) const { delete p; }
namespace std {
template <>
struct default_delete<mmism::Detector3DState> {
  void operator()(mmism::Detector3DState* p) const;
};
}  // namespace std
namespace mmism {

class Detector3D {
 public:
  Detector3D(const WeightsFile& weights, const Config& cfg);  // throws WeightsError
  ~Detector3D();

  // Buffers planned for cfg.num_points and per-thread slots for max_threads threads (default:
  // the machine's hardware threads, at most 64 — a slot holds ~2 MB of SA blocks); run()
  // with more threads uses max_threads. The modules follow CONTRIBUTING.md's module protocol;
  // this class composes them and is the only place that knows the graph.
  std::unique_ptr<Detector3DState> make_state() const;
  std::unique_ptr<Detector3DState> make_state(int max_threads) const;
  // Throws mmism::Error on bad input (non-finite points or pose, missing seg_prob / rgb, bad
  // intrinsics, a state of another detector). No valid depth pixel: no boxes, not an error.
  // Allocates nothing (det.points beyond cfg.num_points rows grow the plan once).
  // Timings: wall ms of det.sampling, backbone_pc.sa1..sa4, backbone_pc.fp1, fp2+fusion+vgen,
  // pnet.agg, pnet.mlp, det.decode, det.nms (with GFLOP of their MLPs); plus entries ending in
  // " cpu" (sa1.fps cpu, sa1.ballq cpu, sa1.group cpu, sa1.mlp cpu, ..., fp2 cpu,
  // fusion+vgen cpu): thread time of the parts of those stages, which overlap when threads > 1
  // — do not add them to the wall entries.
  void run(const Det3DInput& in, Detector3DState& state, int threads,
           std::vector<StageTime>* timings) const;
  // run() in two parts, for a caller that runs the start of the branch beside other work
  // (model.cpp: beside the 2D heads). run_front(): validation, steps 1-4 (det.sampling) and the
  // set-abstraction work `front` names; it does not read in.seg_prob. run_rest(): the rest to
  // det.nms, on the same frame and state (it checks in.seg_prob). run() is run_front(in,
  // state, {}, ...) then run_rest(); any split gives the same bits. A sampled next layer
  // reports "sa1.sampling" (wall) in run_front() and its " cpu" parts in run_rest().
  void run_front(const Det3DInput& in, Detector3DState& state, const Det3DFront& front, int threads,
                 std::vector<StageTime>* timings) const;
  void run_rest(const Det3DInput& in, Detector3DState& state, int threads,
                std::vector<StageTime>* timings) const;

  // Kept boxes of the last run, upright and world fields filled, highest score first.
  static const std::vector<Box3D>& boxes(const Detector3DState& s);
  // Stage tensor by its `mmism dump` name, shapes as tools/mmism_ref/det3d.py: det.points
  // N x (3+d), backbone_pc.sa{1..4}_xyz K x 3, _inds K, _features C x K, backbone_pc.fp2_features,
  // fusion.features, vgen.vote_features C x 1024, vgen.vote_xyz 1024 x 3, pnet.scores P x 114,
  // pnet.aggregated_xyz P x 3, pnet.aggregated_inds P, det.proposal_boxes P x 9 (all decoded
  // proposals), det.proposal_counts P (points inside, counted only above the objectness
  // threshold and only up to det_min_points_in_box), det.boxes K x 9 (centre 3, size 3,
  // heading, class, objectness; kept order). Index tensors are stored as floats. Built from
  // the run's buffers on first request after a run (run() pays nothing for them); nullptr if
  // not computed (e.g. a frame without valid points has only det.points and det.boxes).
  static const Tensor* stage(const Detector3DState& s, const std::string& name);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmism
