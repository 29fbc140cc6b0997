// The `mmism run` panel (vis/<id>_<ts>.jpg), 2 x 2 tiles at twice the input size:
//   RGB with skeletons and projected 3D boxes  | depth colour map (turbo) over the frame's own
//     (only the min_score-or-better, at most       depth range, with a labelled colour bar
//     max_boxes / max_people best; one colour
//     per class, labelled with name and score)
//   label overlay (RGB blended with a class     | bird's-eye view of the upright frame: range
//     palette) with a legend of the classes       rings labelled in metres, the selected boxes,
//     present (largest first)                     the depth points drawn over them
// Missing results leave their tile grey with a note; random weights stamp "RANDOM WEIGHTS" on
// every tile. No OpenCV types in this header.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/io/write.h"  // Durability

namespace mmism::io {

struct PanelInput {
  const uint8_t* rgb = nullptr;  // width x height x 3
  int width = 0, height = 0;
  const float* depth = nullptr;     // metres, or nullptr
  const uint8_t* labels = nullptr;  // class indices, or nullptr
  const std::vector<Person>* people = nullptr;
  const std::vector<Box3D>* boxes = nullptr;
  const std::vector<std::string>* det_class_names = nullptr;
  float fx = 0, fy = 0, cx = 0, cy = 0;
  bool has_pose = false;
  std::array<double, 16> pose{};  // camera->world
  float min_depth = 0.1f, max_depth = 10.f;
  std::string title;  // image id
  const std::vector<std::string>* seg_class_names = nullptr;  // legend names (else "class k")
  float min_score = 0.3f;              // boxes and people scoring less are not drawn
  int max_boxes = 15, max_people = 10;  // at most this many of the best
  float min_keypoint_score = 0.1f;     // keypoints (and their bones) below are not drawn
  bool random_weights = false;         // stamp "RANDOM WEIGHTS" on every tile
};

// JPEG bytes of the panel.
std::string render_panel_jpg(const PanelInput& in, int quality = 85);
void write_panel_jpg(const std::string& path, const PanelInput& in, Durability durability = Durability::Fsync);

}  // namespace mmism::io
