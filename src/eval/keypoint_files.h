// Readers of the two keypoint files of `mmism eval`: a COCO person-keypoints ground-truth file
// (`images`, `annotations` with keypoints, bbox, area, iscrowd, num_keypoints) and the COCO
// keypoint results list `mmism run` writes (poses.json: image_id, keypoints, score). Images
// are keyed by their file name without folder and extension ("<id>_<ts>"), the image_id of
// the results. Throw std::runtime_error naming the file and the problem.
#pragma once
#include <string>
#include <vector>

#include "src/eval/keypoint_ap.h"

namespace mmism::eval {

// Annotations of category 1 (or without category); `images` gets every image's key.
std::vector<KeypointGt> read_coco_keypoints(const std::string& path, std::vector<std::string>* images);
std::vector<KeypointDet> read_keypoint_results(const std::string& path);

}  // namespace mmism::eval
