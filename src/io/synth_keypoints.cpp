// COCO person-keypoints ground truth of the synthetic people. A keypoint is v = 0 (written as
// 0, 0, 0) when it projects outside the image or behind the camera, v = 2 when the pixel it
// falls on shows this person's surface no further than its limb radius in front of it (the
// exact depth buffer), else v = 1 (occluded, by furniture, another person or the person's own
// limbs). bbox = the person's visible pixels together with every keypoint of v > 0; area = the
// visible pixel count (COCO's segment area; the bbox area when no pixel is visible).
// Coordinates follow docs/model.md §0: pixel centres at integer coordinates.
#include <algorithm>
#include <cmath>

#include "src/io/synth_scene.h"

namespace mmism::io::synth {

nlohmann::json person_annotations(const Room& room, const Camera& cam, const RenderedFrame& im,
                                  int image_id, int* next_id) {
  nlohmann::json out = nlohmann::json::array();
  const M3 R_wc = cam.R.transpose();
  for (size_t p = 0; p < room.people.size(); ++p) {
    const int owner = kOwnerPerson + static_cast<int>(p);
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    long long pixels = 0;
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u)
        if (im.owner[static_cast<size_t>(v) * kW + u] == owner) {
          ++pixels;
          x0 = std::min(x0, u - 0.5);
          x1 = std::max(x1, u + 0.5);
          y0 = std::min(y0, v - 0.5);
          y1 = std::max(y1, v + 0.5);
        }
    nlohmann::json kps = nlohmann::json::array();
    int labelled = 0;
    for (int k = 0; k < 17; ++k) {
      const V3 pc = R_wc * (room.people[p].keypoints[k] - cam.c);
      const double x = kFx * pc.x() / pc.z() + kCx, y = kFy * pc.y() / pc.z() + kCy;
      const long u = std::lround(x), v = std::lround(y);
      if (!(pc.z() > 0.05) || u < 0 || v < 0 || u >= kW || v >= kH) {
        kps.insert(kps.end(), {0.0, 0.0, 0});
        continue;
      }
      const size_t i = static_cast<size_t>(v) * kW + u;
      const bool seen = im.owner[i] == owner && im.depth[i] >= pc.z() - room.people[p].slack[k];
      kps.insert(kps.end(), {x, y, seen ? 2 : 1});
      ++labelled;
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
    if (labelled == 0 && pixels == 0) continue;  // not in this frame
    const double w = x1 - x0, h = y1 - y0;
    nlohmann::json a;
    a["id"] = (*next_id)++;
    a["image_id"] = image_id;
    a["category_id"] = 1;
    a["iscrowd"] = 0;
    a["keypoints"] = kps;
    a["num_keypoints"] = labelled;
    a["bbox"] = {x0, y0, w, h};
    a["area"] = pixels > 0 ? static_cast<double>(pixels) : w * h;
    out.push_back(a);
  }
  return out;
}

nlohmann::json coco_person_category() {
  nlohmann::json c;
  c["id"] = 1;
  c["name"] = "person";
  c["supercategory"] = "person";
  c["keypoints"] = {"nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
                    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
                    "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"};
  c["skeleton"] = {{16, 14}, {14, 12}, {17, 15}, {15, 13}, {12, 13}, {6, 12}, {7, 13},
                   {6, 7},   {6, 8},   {7, 9},   {8, 10},  {9, 11},  {2, 3},  {1, 2},
                   {1, 3},   {2, 4},   {3, 5},   {4, 6},   {5, 7}};
  return c;
}

}  // namespace mmism::io::synth
