// `<id>_3dod_annotation.json` (docs/data.md) and the prediction box files of `mmism run`,
// which use the same schema plus "score".
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/io/file_probe.h"
#include "src/io/scene.h"

namespace mmism::io {
namespace {

using json = nlohmann::json;

template <class Error>
std::string read_text(const std::string& path) {
  try {
    return read_file_bytes(path, "box file");
  } catch (const FrameError& e) {
    throw Error(e.what());
  }
}

template <class Error>
std::vector<GtBox> parse_boxes(const std::string& text, const std::string& path, std::vector<float>* scores) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(path + ": malformed JSON: " + e.what());
  }
  std::vector<GtBox> boxes;
  if (!j.is_object()) throw Error(path + ": expected a JSON object with a \"data\" list");
  // Some real annotation files have an empty or missing "data" list: a scene without boxes.
  if (!j.contains("data") || j["data"].is_null()) return boxes;
  const json& data = j["data"];
  if (!data.is_array()) throw Error(path + ": \"data\" is not a list");
  for (size_t i = 0; i < data.size(); ++i) {
    const json& b = data[i];
    const std::string where = path + ": data[" + std::to_string(i) + "]";
    try {
      if (!b.is_object()) throw Error(where + ": not an object");
      if (!b.contains("label") || !b["label"].is_string()) throw Error(where + ": no \"label\" string");
      if (!b.contains("segments") || !b["segments"].is_object() ||
          !b["segments"].contains("obbAligned") || !b["segments"]["obbAligned"].is_object())
        throw Error(where + ": no segments.obbAligned");
      const json& obb = b["segments"]["obbAligned"];
      auto numbers = [&](const char* key, size_t n, double* out) {
        if (!obb.contains(key) || !obb[key].is_array() || obb[key].size() != n)
          throw Error(where + ": segments.obbAligned." + key + " must be a list of " +
                      std::to_string(n) + " numbers");
        for (size_t k = 0; k < n; ++k) {
          if (!obb[key][k].is_number())
            throw Error(where + ": segments.obbAligned." + key + " must hold numbers");
          out[k] = obb[key][k].get<double>();
          if (!std::isfinite(out[k]))
            throw Error(where + ": segments.obbAligned." + key + " holds NaN or infinity");
        }
      };
      GtBox box;
      box.label = normalize_label(b["label"].get<std::string>());
      numbers("centroid", 3, box.centroid.data());
      numbers("axesLengths", 3, box.lengths.data());
      numbers("normalizedAxes", 9, box.axes.data());
      for (double l : box.lengths)
        if (l < 0) throw Error(where + ": negative axesLengths");
      if (scores) {
        if (!b.contains("score") || !b["score"].is_number())
          throw Error(where + ": no \"score\" number (required in prediction files)");
        const double s = b["score"].get<double>();
        if (!std::isfinite(s)) throw Error(where + ": score is NaN or infinite");
        scores->push_back(static_cast<float>(s));
      }
      boxes.push_back(box);
    } catch (const json::exception& e) {
      throw Error(where + ": " + e.what());
    }
  }
  return boxes;
}

}  // namespace

std::vector<GtBox> read_annotation(const std::string& path) {
  if (path.empty()) return {};
  return parse_annotation_text(read_text<SceneError>(path), path);
}

std::vector<GtBox> parse_annotation_text(const std::string& text, const std::string& path) {
  return parse_boxes<SceneError>(text, path, nullptr);
}

std::vector<GtBox> read_boxes_json(const std::string& path, std::vector<float>* scores) {
  return parse_boxes_text(read_text<FrameError>(path), path, scores);
}

std::vector<GtBox> parse_boxes_text(const std::string& text, const std::string& path,
                                    std::vector<float>* scores) {
  std::vector<float> local;
  std::vector<float>* s = scores ? scores : &local;
  s->clear();
  return parse_boxes<FrameError>(text, path, s);
}

}  // namespace mmism::io
