// The evaluation driver behind `mmism eval --pred DIR --gt SCENE_OR_ROOT`: walks the ground-truth
// frames and reads the predictions `mmism run` wrote (docs/interfaces.md):
//   PRED/<id>/depth/<id>_<ts>.png   uint16 mm       vs lowres_depth         -> AbsRel, RMS, δ<1.25
//   PRED/<id>/boxes/<id>_<ts>.json  world boxes     vs per-frame GT boxes   -> mAP@0.25 (VOC)
//   PRED/<id>/seg/<id>_<ts>.png     uint8 ADE index vs seg_teacher/ if any  -> accuracy, mIoU
// Missing prediction files are counted, not fatal: a frame without a depth / seg file adds
// nothing to those metrics; a posed frame without a box file keeps its ground truth (its boxes
// count as missed). A kind with no prediction file at all reports no metric (null), not zero.
// Frames without a pose (or without GT depth or intrinsics) are left out of the 3D metric.
// Unreadable files are listed in `errors` and the frame is skipped for that metric.
#pragma once
#include <string>
#include <vector>

#include "src/eval/average_precision.h"
#include "src/eval/depth_metrics.h"

namespace mmism::eval {

struct EvalOptions {
  double iou_threshold = 0.25;
  int min_points = 20;  // per-frame GT: a box needs more than this many depth points
  int stride = 2;
};

struct EvalReport {
  std::string pred_dir, gt;
  int scenes = 0, frames = 0;
  int scenes_without_predictions = 0;  // no PRED/<id>/ folder

  // depth
  int depth_frames = 0, depth_missing = 0, depth_gt_missing = 0;
  DepthMetrics depth;
  bool has_depth() const { return depth_frames > 0; }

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
