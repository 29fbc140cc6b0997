// VOC all-point average precision for 3D boxes (ARKitScenes eval_utils.py semantics).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "src/io/scene.h"

namespace mmism::eval {

struct ScoredBox {
  std::string image_id;  // "<video_id>_<ts>"
  float score = 0;       // unused for ground truth
  io::GtBox box;         // box.label = class name
};

struct ApResult {
  int npos = 0;  // ground-truth boxes
  int ndet = 0;  // detections
  int tp = 0;
  double recall = 0;     // final recall tp/npos (0 without ground truth)
  double precision = 0;  // final precision tp/ndet
  double ap = 0;         // meaningful only when npos > 0
};

// All-point interpolated AP: sentinels (0, rec.., 1) / (0, prec.., 0), monotone precision
// envelope from the right, sum of Δrecall · precision where recall changes.
double voc_ap(const std::vector<double>& rec, const std::vector<double>& prec);

// One class. Detections sorted by score (stable: equal scores keep their order); each takes the
// ground-truth box of its image with the highest IoU; it is a true positive iff that IoU is
// > iou_threshold (strictly) and that box is not matched yet, else a false positive (VOC rule of
// eval_utils.py: a duplicate of a matched box is an FP even if another box overlaps > threshold).
// Detections in images without ground truth are FPs. recall = tp/npos (exactly; eval_utils.py
// adds 1e-4 to npos, which would keep a perfect AP just below 1).
ApResult average_precision(std::vector<ScoredBox> dets,
                           const std::map<std::string, std::vector<io::GtBox>>& gt_by_image,
                           double iou_threshold = 0.25);

struct DetectionResult {
  std::vector<std::string> classes;
  std::vector<ApResult> per_class;
  double map = 0;           // mean AP over classes with ground truth (0 if none)
  int classes_with_gt = 0;
};
// All classes: boxes whose label is not in `classes` are ignored on both sides.
DetectionResult evaluate_detections(const std::vector<ScoredBox>& dets,
                                    const std::vector<ScoredBox>& gts,
                                    const std::vector<std::string>& classes,
                                    double iou_threshold = 0.25);

// The 17 ARKitScenes 3DOD classes in their order (docs/model.md §8).
const std::vector<std::string>& arkitscenes_classes();

}  // namespace mmism::eval
