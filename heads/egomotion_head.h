// Ego-motion head (docs/model.md §5): squeeze Conv1x1(528,256)+ReLU on F_t and F_{t+1}
// (F = C5‖S5), concat [F_t ; F_{t+1}], pose0 Conv3x3(512,256)+ReLU, pose1 Conv3x3(256,256)+ReLU,
// pose2 Conv1x1(256,6), mean over H,W, x0.01 -> axis-angle (3), translation (3) of T_{t->t+1}.
// squeeze is per frame, so the state keeps the previous frame's squeezed 256 x 6 x 8 map, not
// its 528-channel features.
#pragma once
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class EgoMotionHead {
 public:
  struct Work {
    Tensor cat;   // [previous squeezed ; current squeezed], 512 x h x w
    Tensor prev;  // previous frame's squeezed map
    Tensor h0, h1, p;
    bool has_prev = false;
  };

  EgoMotionHead() = default;
  // in_c x h x w: F_t (C5‖S5).
  EgoMotionHead(const WeightsFile& weights, const std::string& prefix, int in_c, int h, int w);

  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  // GFLOP of a frame with a previous frame (squeeze once + pose convs).
  double gflop() const { return flops_ * 1e-9; }

  // Squeezes `features` (this frame) and, when a previous frame was seen, writes the motion
  // previous -> this frame into pose[6] and returns true. The squeezed map is kept either way.
  bool run(ConstCHW features, Work& work, float* pose, float* scratch, int threads) const;
  static void reset(Work& work) { work.has_prev = false; }
  // The squeezed map the next run() takes as the previous frame's (copied out: empty when
  // there is none), and the way back in (empty: as reset()); false on a wrong size.
  static void copy_previous(const Work& work, std::vector<float>& out);
  static bool set_previous(Work& work, const std::vector<float>& in);

 private:
  int in_c_ = 0, h_ = 0, w_ = 0;
  Conv2d squeeze_, pose0_, pose1_, pose2_;
  size_t scratch_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
