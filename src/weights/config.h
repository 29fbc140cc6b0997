// Model configuration carried in the weights file (docs/model.md §9). The JSON keys are
// documented in weights_format/SPEC.md; parse_config validates every field and throws
// WeightsError naming the file and the key.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace mmism {

// Defaults of the class-name and mean-size keys (ADE20K-150 order; ARKitScenes 3DOD order and the
// mean sizes of docs/model.md §8).
const std::vector<std::string>& ade20k_class_names();
const std::vector<std::string>& arkitscenes_class_names();
const std::vector<std::array<float, 3>>& arkitscenes_mean_sizes();

struct Config {
  int format_version = 1;
  int input_height = 192, input_width = 256;
  std::array<float, 3> rgb_mean{0.485f, 0.456f, 0.406f};
  std::array<float, 3> rgb_std{0.229f, 0.224f, 0.225f};
  float min_depth = 0.1f, max_depth = 10.f;
  std::vector<std::string> tasks;  // subset of depth, seg, pose, det, ego present in the file

  // Segmentation
  std::vector<std::string> seg_class_names = ade20k_class_names();  // 150

  // Pose (CenterNet multi_pose)
  int pose_num_joints = 17;
  int pose_top_k = 100;
  float pose_joint_threshold = 0.1f;   // hm_hp peak threshold for snapping
  float pose_snap_ratio = 0.3f;        // max snap distance relative to max(box w, h)
  float pose_score_threshold = 0.1f;   // detections below are not reported by the CLI
  int output_stride = 4;

  // 3D detection
  int num_points = 20000;
  bool use_color = true, use_height = true, semantic_fusion = true;
  std::vector<std::string> det_class_names = arkitscenes_class_names();          // 17
  std::vector<std::array<float, 3>> det_mean_sizes = arkitscenes_mean_sizes();  // 17 x (dx, dy, dz)
  int num_heading_bin = 12;
  int num_proposal = 256;
  float det_objectness_threshold = 0.05f;
  float det_nms_iou = 0.25f;
  int det_min_points_in_box = 5;

  bool has_task(const std::string& t) const;
  int point_feature_dim() const { return (use_color ? 3 : 0) + (use_height ? 1 : 0); }
};

// `source` names the file in error messages. Missing keys take the defaults above, except
// `tasks`, which is required; unknown keys are ignored (see weights_format/SPEC.md).
Config parse_config(const std::string& json_text, const std::string& source);
std::string config_to_json(const Config& c);  // pretty JSON, for `mmism info`

}  // namespace mmism
