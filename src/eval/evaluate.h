// The evaluation driver behind `mmism eval --pred DIR --gt SCENE_OR_ROOT`: walks the ground-truth
// frames and reads the predictions `mmism run` wrote (docs/interfaces.md):
//   PRED/<id>/depth/<id>_<ts>.png   uint16 mm       vs gt_depth/ when the scene has it, else
//                                                   lowres_depth            -> AbsRel, RMS, δ<1.25
//   PRED/<id>/boxes/<id>_<ts>.json  world boxes     vs per-frame GT boxes   -> mAP@0.25 (VOC)
//   PRED/<id>/seg/<id>_<ts>.png     uint8 ADE index vs seg_teacher/ if any  -> accuracy, mIoU
//   PRED/<id>/poses.json            COCO results    vs <id>_frames/person_keypoints.json if any
//                                                   -> OKS AP, AP@.5, AP@.75 (keypoint_ap.h)
//   PRED/<id>/egomotion.traj        .traj           vs the scene's .traj    -> RPE per frame pair
//                                                   beside the identity baseline
// With a depth baseline (depth_baseline.h) the upsampled sparse LiDAR grid of lowres_depth is
// scored against the same ground truth on the same frames as the model (all frames with ground
// truth when there is no depth prediction).
// Missing prediction files are counted, not fatal: a frame without a depth / seg file adds
// nothing to those metrics; a posed frame without a box file keeps its ground truth (its boxes
// count as missed). A kind with no prediction file at all reports no metric (null), not zero.
// Frames without a pose (or without GT depth or intrinsics) are left out of the 3D metric.
// Unreadable files are listed in `errors` and the frame is skipped for that metric.
#pragma once
#include <string>
#include <vector>

#include "src/eval/average_precision.h"
#include "src/eval/depth_baseline.h"
#include "src/eval/depth_metrics.h"
#include "src/eval/keypoint_ap.h"
#include "src/eval/trajectory_error.h"

namespace mmism::eval {

struct EvalOptions {
  double iou_threshold = 0.25;
  int min_points = 20;  // per-frame GT: a box needs more than this many depth points
  int stride = 2;
  DepthBaseline baseline = DepthBaseline::kNone;
};

struct EvalReport {
  std::string pred_dir, gt;
  int scenes = 0, frames = 0;
  int scenes_without_predictions = 0;  // no PRED/<id>/ folder

  // depth
  int depth_frames = 0, depth_missing = 0, depth_gt_missing = 0;
  int depth_gt_exact = 0;  // frames scored against gt_depth/ (the others: lowres_depth)
  DepthMetrics depth;
  bool has_depth() const { return depth_frames > 0; }
  DepthBaseline baseline = DepthBaseline::kNone;
  int baseline_frames = 0;
  DepthMetrics baseline_depth;

  // poses
  int pose_gt_scenes = 0, pose_scenes = 0, pose_missing = 0;  // scenes with GT / with poses.json
  KeypointApResult pose;
  bool has_pose() const { return pose_scenes > 0 && pose.has_gt; }

  // ego-motion
  int ego_scenes = 0, ego_missing = 0;
  RpeAccumulator rpe;
  bool has_ego() const { return rpe.pairs > 0; }

  // 3D boxes
  int det_frames = 0;           // posed frames with GT depth, intrinsics and a box file
  int det_missing = 0;          // posed frames without a box file
  int det_frames_no_pose = 0;   // frames left out of the 3D metric (no pose / no GT depth)
  DetectionResult det;
  bool has_det() const { return det_frames > 0; }

  // labels
  int seg_gt_frames = 0, seg_frames = 0, seg_missing = 0;
  long long seg_pixels = 0;
  double seg_accuracy = 0, seg_miou = 0;
  bool has_seg() const { return seg_frames > 0; }

  std::vector<std::string> errors;  // "<file>: <problem>" for unreadable GT or prediction files
};

// Throws io::SceneError for an unusable ground truth (see io::find_scenes) or prediction folder
// (missing, not a folder, or holding no folder for any ground-truth scene).
EvalReport evaluate(const std::string& pred_dir, const std::string& gt_scene_or_root,
                    const EvalOptions& opt = {});

std::string format_report(const EvalReport& r);  // the human-readable table
std::string report_json(const EvalReport& r);    // everything, pretty JSON

}  // namespace mmism::eval
