// Human pose AP over OKS with the COCO keypoint protocol (pycocotools COCOeval, iouType
// "keypoints"): the 17 COCO sigmas, area range "all", maxDets 20, OKS thresholds
// .50:.05:.95, 101-point interpolated precision. Semantics, per image: detections sorted by
// score (stable) and cut to the 20 best; ground truths with iscrowd or num_keypoints == 0 are
// "ignored" (sorted last; a detection matched to one counts neither way); each detection takes
// the unmatched (crowd: any) ground truth of highest OKS >= the threshold, preferring
// non-ignored ones. Over all images: detections sorted by score (stable, images in key order),
// precision made monotone from the right, sampled at recall 0, .01, ..., 1 (first point with
// recall >= r, else 0). AP = mean of the samples (and over thresholds); undefined (has_gt
// false) without non-ignored ground truth.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace mmism::eval {

struct KeypointGt {
  std::string image;             // any key shared with the detections, e.g. "<id>_<ts>"
  std::array<double, 51> kp{};   // x, y, v per keypoint (COCO order)
  std::array<double, 4> bbox{};  // x, y, w, h
  double area = 0;
  bool ignore = false;           // iscrowd or num_keypoints == 0
  bool crowd = false;            // iscrowd (may match several detections)
};

struct KeypointDet {
  std::string image;
  std::array<double, 51> kp{};  // x, y, score per keypoint (the score is not used)
  double score = 0;
};

// COCOeval.computeOks for one pair: with labelled keypoints (v > 0) the mean of
// exp(-d² / (2 · area · (2σ)²)) over them; without, the distance to the bbox enlarged by its
// size on each side, over all 17.
double oks(const KeypointGt& g, const KeypointDet& d);

struct KeypointApResult {
  bool has_gt = false;
  int images = 0, gts = 0, dets = 0;  // gts: non-ignored; dets: after the per-image cut
  double ap = 0, ap50 = 0, ap75 = 0;
  std::array<double, 10> ap_at{}, recall_at{};  // per OKS threshold .50 .. .95
};

// As COCOeval's imgIds = the ground-truth file's images: the caller passes only detections of
// images of the ground-truth file (those without people included; their detections are FPs).
KeypointApResult evaluate_keypoints(const std::vector<KeypointGt>& gts,
                                    const std::vector<KeypointDet>& dets, int max_dets = 20);

}  // namespace mmism::eval
