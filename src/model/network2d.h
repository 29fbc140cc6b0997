// The 2D network (docs/model.md §1-7): RegNetX-400MF and sparse-depth backbones, BiFPN neck,
// depth / segmentation / pose / ego-motion heads. Immutable after construction; all per-run
// buffers live in Network2DState, planned once by make_state() and reused by every run.
#pragma once
#include <array>
#include <memory>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "heads/pose_decode.h"
#include "src/runtime/tensor.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct Net2DRequest {
  bool depth = false, seg = false, pose = false, ego = false;
};

class Network2DState;  // defined in network2d.cpp

}  // namespace mmism
// Added by G2 (model.cpp): Model's State owns a unique_ptr<Network2DState> and destroys it where the
// type is incomplete, so the deleter is declared here and defined out of line in network2d.cpp:
//   void std::default_delete<mmism::Network2DState>::operator()(mmism::Network2DState* p) const { delete p; }
namespace std {
template <>
struct default_delete<mmism::Network2DState> {
  void operator()(mmism::Network2DState* p) const;
};
}  // namespace std
namespace mmism {

class Network2D {
 public:
  // Loads the parts of every task in cfg.tasks; throws WeightsError (file, tensor, problem).
  Network2D(const WeightsFile& weights, const Config& cfg);
  ~Network2D();
  bool supports(const Net2DRequest& req, std::string* missing) const;

  std::unique_ptr<Network2DState> make_state() const;
  // rgb: 3 x 192 x 256, normalised; sparse: 2 x 48 x 64 (depth, validity). Computes only what
  // `req` needs (depth alone skips the neck; pose alone skips the spd backbone and the decoder).
  void run(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req, Network2DState& state,
           int threads, std::vector<StageTime>* timings) const;
  // run() in parts, for a caller that runs some beside other work (model.cpp: the depth head
  // beside the other heads): run_front() = run_backbones(), which validates and runs the
  // backbones, then run_depth(), the depth head; run_heads() the neck and the seg, pose and ego
  // heads of the same request and state. run_depth() and run_heads() use disjoint scratch
  // (planned once by make_state()), so they may run at the same time on two threads.
  void run_front(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req, Network2DState& state,
                 int threads, std::vector<StageTime>* timings) const;
  void run_backbones(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req, Network2DState& state,
                     int threads, std::vector<StageTime>* timings) const;
  void run_depth(const Net2DRequest& req, Network2DState& state, int threads,
                 std::vector<StageTime>* timings) const;
  void run_heads(const Net2DRequest& req, Network2DState& state, int threads,
                 std::vector<StageTime>* timings) const;

  // Outputs of the last run (nullptr / empty when not computed).
  static const Tensor* depth(const Network2DState& s);     // [1,1,192,256] metres
  static const Tensor* seg_prob(const Network2DState& s);  // [1,150,48,64] softmax of logits
  static const std::vector<uint8_t>* labels(const Network2DState& s);  // 192*256
  static const std::vector<PoseDetection>* poses(const Network2DState& s);  // top-K, decode order
  // Ego-motion T_{t-1 -> t} (axis-angle 3, translation 3); false on the first frame.
  static bool ego(const Network2DState& s, std::array<double, 6>& out);
  static void reset_sequence(Network2DState& s);  // forget the previous frame's features
  // The previous frame's features for the next run's ego-motion (State::copy_sequence_to).
  static void copy_sequence(const Network2DState& s, std::vector<float>& out);
  // false when `features` has the wrong size (or there is no ego head and it is not empty).
  static bool set_sequence(Network2DState& s, const std::vector<float>& features);
  // Stage tensor by its `mmism dump` name (docs/interfaces.md), nullptr if not computed by the last
  // run: backbone_rgb.c1..c5, backbone_spd.s2..s5, neck.p2..p5, head_depth.disp0 / .depth,
  // head_seg.logits / .prob / .labels ([1,H,W], class indices as floats), head_pose.<head> (raw),
  // head_pose.detections (K x 40, input pixels), head_pose.joint_scores (K x 17),
  // head_egomotion.pose ([1,6]), ego.features (C5‖S5). Returns a copy held in the state (valid
  // until the next stage() call for that name); not for the hot path.
  static const Tensor* stage(const Network2DState& s, const std::string& name);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmism
