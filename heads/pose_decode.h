// CenterNet multi_pose_decode (docs/model.md §7), batch 1, one class, exactly as the reference
// tools/mmism_ref/pose_decode.py: sigmoid on hm / hm_hp, 3x3 max-pool peak NMS (plateaus keep
// every tied cell), top-K with ties to the lower flat index, hps offsets from the integer centre,
// reg sub-pixel centre, wh box; joints snap to the nearest hm_hp peak (top-K per joint, peaks with
// score <= threshold ignored) unless that peak lies outside the box, its score < threshold, or it
// is farther than snap_ratio * max(box w, h). Boxes and joints x output_stride.
#pragma once
#include <array>
#include <cstddef>
#include <vector>

#include "src/runtime/tensor.h"

namespace mmism {

// One CenterNet multi_pose detection in input pixels (output-stride coordinates x 4):
// the 40 values of CenterNet's decode (bbox 4, score 1, keypoints 17x2, class 1) plus a score
// per joint: the hm_hp peak score where the joint was snapped to a peak, else 0.
struct PoseDetection {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0, score = 0;
  std::array<float, 34> kps{};
  std::array<float, 17> kp_scores{};
};

struct PoseDecodeParams {
  int top_k = 100;
  float joint_threshold = 0.1f;
  float snap_ratio = 0.3f;
  int output_stride = 4;
};

// Raw (pre-sigmoid) head outputs, each C x h x w.
struct PoseHeadMaps {
  ConstCHW hm, wh, reg, hps, hm_hp, hp_offset;
};

class PoseDecoder {
 public:
  static constexpr int kJoints = 17;  // PoseDetection holds 17 joints
  static constexpr int kDetCols = 4 + 1 + 2 * kJoints + 1;  // CenterNet's 40 columns

  struct Work {
    std::vector<float> sig, rowmax, heat;     // one map: sigmoid, 3-wide row max, NMS'ed
    std::vector<float> peak_val;              // non-zero NMS'ed values, ascending index
    std::vector<int> peak_idx, sort_scratch;  // their indices; top-K scratch
    std::vector<int> sel, inds;               // top-K positions in the peak list; centres (K)
    std::vector<float> sel_val, scores;       // K
    std::vector<int> hp_inds;                 // J x K
    std::vector<float> hp_score, hp_x, hp_y;  // J x K
    std::vector<int> hp_live, hp_nlive;       // per joint: peaks that can be nearest (J x K), count
    std::vector<float> boxes, kps;            // K x 4 (output scale), K x 2J
  };

  PoseDecoder() = default;
  // h x w: head map size; K = min(params.top_k, h*w).
  PoseDecoder(int h, int w, const PoseDecodeParams& params);

  int k() const { return k_; }
  void plan(Work& work) const;
  // Fills out[0..K) (out must hold K, resized by the caller once), det (K x 40, may be null),
  // joint_scores (K x 17, may be null). Allocates nothing.
  void decode(const PoseHeadMaps& maps, Work& work, PoseDetection* out, float* det,
              float* joint_scores) const;

 private:
  // NMS'ed sigmoid of one raw map, then its top-K (ties: lower index first) into inds / scores.
  void peaks_topk(const float* raw, Work& wk, int* inds, float* scores) const;

  int h_ = 0, w_ = 0, k_ = 0;
  PoseDecodeParams p_;
};

}  // namespace mmism
