// JSON and text writers: COCO keypoint results, 3D boxes in the annotation schema, .traj.
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "src/io/write.h"

namespace mmism::io {

std::string poses_json(const std::vector<PoseRecord>& records) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& r : records) {
    const Person& p = r.person;
    nlohmann::json kps = nlohmann::json::array();
    for (const Keypoint& k : p.keypoints) {
      kps.push_back(k.x);
      kps.push_back(k.y);
      kps.push_back(k.score);
    }
    list.push_back({{"image_id", r.image_id},
                    {"category_id", 1},
                    {"bbox", {p.x1, p.y1, p.x2 - p.x1, p.y2 - p.y1}},
                    {"keypoints", kps},
                    {"score", p.score}});
  }
  return list.dump(1) + "\n";
}

void write_poses_json(const std::string& path, const std::vector<PoseRecord>& records) {
  write_file_atomic(path, poses_json(records));
}

std::string boxes_json(const std::vector<Box3D>& boxes, const std::vector<std::string>& class_names,
                       const std::string& image_id) {
  nlohmann::json data = nlohmann::json::array();
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box3D& b = boxes[i];
    std::string label = b.label >= 0 && size_t(b.label) < class_names.size()
                            ? class_names[b.label]
                            : "class_" + std::to_string(b.label);
    nlohmann::json axes = nlohmann::json::array();
    for (double v : b.axes) axes.push_back(v);
    data.push_back(
        {{"uid", image_id + "_" + std::to_string(i)},
         {"label", label},
         {"score", b.score},
         {"segments",
          {{"obbAligned",
            {{"centroid", {b.centroid[0], b.centroid[1], b.centroid[2]}},
             {"axesLengths", {b.lengths[0], b.lengths[1], b.lengths[2]}},
             {"normalizedAxes", axes}}}}}});
  }
  nlohmann::json doc = {{"image_id", image_id}, {"data", data}};
  return doc.dump(1) + "\n";
}

void write_boxes_json(const std::string& path, const std::vector<Box3D>& boxes,
                      const std::vector<std::string>& class_names, const std::string& image_id,
                      Durability durability) {
  write_file_atomic(path, boxes_json(boxes, class_names, image_id), durability);
}

std::string traj_text(const std::vector<TrajEntry>& entries) {
  std::string out;
  char line[512];
  for (const auto& e : entries) {
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R(i, j) = e.world_to_cam[i * 4 + j];
    Eigen::AngleAxisd aa(R);
    Eigen::Vector3d v = aa.axis() * aa.angle();
    if (!std::isfinite(v.norm())) v.setZero();
    std::snprintf(line, sizeof line, "%s %.9g %.9g %.9g %.9g %.9g %.9g\n", e.ts.c_str(), v[0], v[1],
                  v[2], e.world_to_cam[3], e.world_to_cam[7], e.world_to_cam[11]);
    out += line;
  }
  return out;
}

void write_traj(const std::string& path, const std::vector<TrajEntry>& entries) {
  write_file_atomic(path, traj_text(entries));
}

}  // namespace mmism::io
