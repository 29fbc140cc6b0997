#include "src/eval/keypoint_files.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace mmism::eval {
namespace {

nlohmann::json parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

std::array<double, 51> keypoints(const nlohmann::json& a) {
  const auto& k = a.at("keypoints");
  if (!k.is_array() || k.size() != 51) throw std::runtime_error("keypoints must be 51 numbers (17 x 3)");
  std::array<double, 51> out{};
  for (int i = 0; i < 51; ++i) out[i] = k[i].get<double>();
  return out;
}

// read(the JSON of the file at path), every error naming the file: the readers' own checks
// (runtime_error) as they are, nlohmann's access and type errors as "not <kind>".
template <class F>
auto read_json_file(const std::string& path, const char* kind, F&& read) -> decltype(read(nlohmann::json())) {
  const nlohmann::json j = parse_file(path);
  try {
    return read(j);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not " + kind + ": " + e.what());
  }
}

}  // namespace

std::vector<KeypointGt> read_coco_keypoints(const std::string& path, std::vector<std::string>* images) {
  return read_json_file(path, "a COCO person-keypoints file", [&](const nlohmann::json& j) {
    std::vector<KeypointGt> out;
    std::map<long long, std::string> key_of;
    for (const auto& im : j.at("images")) {
      const std::string key = std::filesystem::path(im.at("file_name").get<std::string>()).stem().string();
      key_of[im.at("id").get<long long>()] = key;
      if (images) images->push_back(key);
    }
    for (const auto& a : j.at("annotations")) {
      if (a.contains("category_id") && a["category_id"] != 1) continue;
      const auto it = key_of.find(a.at("image_id").get<long long>());
      if (it == key_of.end()) throw std::runtime_error("annotation of an image_id not in images");
      KeypointGt g;
      g.image = it->second;
      g.kp = keypoints(a);
      const auto& bb = a.at("bbox");
      if (!bb.is_array() || bb.size() != 4) throw std::runtime_error("bbox must be 4 numbers");
      for (int i = 0; i < 4; ++i) g.bbox[i] = bb[i].get<double>();
      g.area = a.at("area").get<double>();
      g.crowd = a.value("iscrowd", 0) != 0;
      int labelled = 0;
      for (int k = 0; k < 17; ++k) labelled += g.kp[3 * k + 2] > 0;
      g.ignore = g.crowd || a.value("num_keypoints", labelled) == 0;
      out.push_back(g);
    }
    return out;
  });
}

std::vector<KeypointDet> read_keypoint_results(const std::string& path) {
  return read_json_file(path, "a COCO keypoint results list", [&](const nlohmann::json& j) {
    std::vector<KeypointDet> out;
    if (!j.is_array()) throw std::runtime_error("must be a list of keypoint results");
    for (const auto& r : j) {
      if (r.contains("category_id") && r["category_id"] != 1) continue;
      KeypointDet d;
      const auto& id = r.at("image_id");
      d.image = id.is_string() ? id.get<std::string>() : std::to_string(id.get<long long>());
      d.kp = keypoints(r);
      d.score = r.at("score").get<double>();
      out.push_back(d);
    }
    return out;
  });
}

}  // namespace mmism::eval
