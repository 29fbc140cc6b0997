// parse_config: the config JSON of a weights file (weights_format/SPEC.md) -> Config, with every
// key type- and range-checked. Errors name the file and the key.
#include "src/weights/config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "src/weights/json_strict.h"
#include "src/weights/weights_file.h"

namespace mmism {

const std::vector<std::string>& ade20k_class_names() {
  static const std::vector<std::string> names = {
      "wall", "building", "sky", "floor", "tree", "ceiling", "road", "bed", "windowpane", "grass",
      "cabinet", "sidewalk", "person", "earth", "door", "table", "mountain", "plant", "curtain",
      "chair", "car", "water", "painting", "sofa", "shelf", "house", "sea", "mirror", "rug", "field",
      "armchair", "seat", "fence", "desk", "rock", "wardrobe", "lamp", "bathtub", "railing",
      "cushion", "base", "box", "column", "signboard", "chest of drawers", "counter", "sand", "sink",
      "skyscraper", "fireplace", "refrigerator", "grandstand", "path", "stairs", "runway", "case",
      "pool table", "pillow", "screen door", "stairway", "river", "bridge", "bookcase", "blind",
      "coffee table", "toilet", "flower", "book", "hill", "bench", "countertop", "stove", "palm",
      "kitchen island", "computer", "swivel chair", "boat", "bar", "arcade machine", "hovel", "bus",
      "towel", "light", "truck", "tower", "chandelier", "awning", "streetlight", "booth",
      "television receiver", "airplane", "dirt track", "apparel", "pole", "land", "bannister",
      "escalator", "ottoman", "bottle", "buffet", "poster", "stage", "van", "ship", "fountain",
      "conveyer belt", "canopy", "washer", "plaything", "swimming pool", "stool", "barrel", "basket",
      "waterfall", "tent", "bag", "minibike", "cradle", "oven", "ball", "food", "step", "tank",
      "trade name", "microwave", "pot", "animal", "bicycle", "lake", "dishwasher", "screen",
      "blanket", "sculpture", "hood", "sconce", "vase", "traffic light", "tray", "ashcan", "fan",
      "pier", "crt screen", "plate", "monitor", "bulletin board", "shower", "radiator", "glass",
      "clock", "flag"};
  return names;
}

const std::vector<std::string>& arkitscenes_class_names() {
  static const std::vector<std::string> names = {
      "cabinet", "refrigerator", "shelf", "stove", "bed", "sink", "washer", "toilet", "bathtub",
      "oven", "dishwasher", "fireplace", "stool", "chair", "table", "tv_monitor", "sofa"};
  return names;
}

const std::vector<std::array<float, 3>>& arkitscenes_mean_sizes() {
  static const std::vector<std::array<float, 3>> sizes = {
      {.505f, .999f, 1.014f}, {.687f, .782f, 1.695f}, {.362f, .966f, 1.357f}, {.572f, .744f, .160f},
      {2.134f, 1.549f, .637f}, {.449f, .498f, .188f}, {.663f, .619f, .875f}, {.625f, .412f, .726f},
      {.788f, 1.689f, .581f}, {.619f, .633f, .714f}, {.644f, .584f, .899f}, {.669f, 1.489f, 1.187f},
      {.411f, .613f, .481f}, {.549f, .498f, .902f}, {.599f, .962f, .619f}, {.055f, .907f, .579f},
      {1.003f, 1.603f, .814f}};
  return sizes;
}

bool Config::has_task(const std::string& t) const {
  return std::find(tasks.begin(), tasks.end(), t) != tasks.end();
}

namespace {

const char* type_of(const nlohmann::json& j) {
  if (j.is_boolean()) return "a bool";
  if (j.is_number_integer() || j.is_number_unsigned()) return "an integer";
  if (j.is_number_float()) return "a float";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "null";
}

// Reads typed keys of one config object; every failure names the source and the key.
class ConfigReader {
 public:
  ConfigReader(const nlohmann::json& j, const std::string& source) : j_(j), source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw WeightsError(source_ + ": config key '" + key + "': " + what);
  }
  const nlohmann::json* find(const std::string& key) const {
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }

  int to_int(const std::string& key, const nlohmann::json& v) const {
    if (v.is_number_integer() || v.is_number_unsigned()) {
      if (v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                                 : (v.get<int64_t>() > std::numeric_limits<int>::max() ||
                                    v.get<int64_t>() < std::numeric_limits<int>::min()))
        fail(key, "integer out of range");
      return static_cast<int>(v.get<int64_t>());
    }
    fail(key, std::string("expected an integer, got ") + type_of(v));
  }
  float to_float(const std::string& key, const nlohmann::json& v) const {
    if (!v.is_number()) fail(key, std::string("expected a number, got ") + type_of(v));
    double d = v.get<double>();
    if (!std::isfinite(d) || std::fabs(d) > std::numeric_limits<float>::max())
      fail(key, "number not finite in float32");
    return static_cast<float>(d);
  }

  void get(const std::string& key, int* out) const {
    if (auto v = find(key)) *out = to_int(key, *v);
  }
  void get(const std::string& key, float* out) const {
    if (auto v = find(key)) *out = to_float(key, *v);
  }
  void get(const std::string& key, bool* out) const {
    if (auto v = find(key)) {
      if (!v->is_boolean()) fail(key, std::string("expected a bool, got ") + type_of(*v));
      *out = v->get<bool>();
    }
  }
  void get(const std::string& key, std::array<float, 3>* out) const {
    if (auto v = find(key)) *out = to_float3(key, *v);
  }
  std::array<float, 3> to_float3(const std::string& key, const nlohmann::json& v) const {
    if (!v.is_array() || v.size() != 3) fail(key, "expected an array of 3 numbers");
    return {to_float(key, v[0]), to_float(key, v[1]), to_float(key, v[2])};
  }
  void get(const std::string& key, std::vector<std::string>* out) const {
    if (auto v = find(key)) {
      if (!v->is_array()) fail(key, std::string("expected an array of strings, got ") + type_of(*v));
      out->clear();
      for (const auto& s : *v) {
        if (!s.is_string()) fail(key, std::string("expected an array of strings, holds ") + type_of(s));
        out->push_back(s.get<std::string>());
      }
    }
  }
  void get(const std::string& key, std::vector<std::array<float, 3>>* out) const {
    if (auto v = find(key)) {
      if (!v->is_array()) fail(key, std::string("expected an array of [x, y, z], got ") + type_of(*v));
      out->clear();
      for (const auto& s : *v) out->push_back(to_float3(key, s));
    }
  }

 private:
  const nlohmann::json& j_;
  const std::string& source_;
};

// Shortest decimal that reads back as the same float, so 0.485f prints as 0.485, not
// 0.48500001430511475.
nlohmann::json float_json(float f) {
  char buf[32];
  for (int prec = 6; prec <= 9; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, static_cast<double>(f));
    if (std::strtof(buf, nullptr) == f) break;
  }
  return std::strtod(buf, nullptr);
}

nlohmann::json to_json_value(int v) { return v; }
nlohmann::json to_json_value(bool v) { return v; }
nlohmann::json to_json_value(float v) { return float_json(v); }
nlohmann::json to_json_value(const std::vector<std::string>& v) { return v; }
nlohmann::json to_json_value(const std::array<float, 3>& a) {
  return nlohmann::json::array({float_json(a[0]), float_json(a[1]), float_json(a[2])});
}
nlohmann::json to_json_value(const std::vector<std::array<float, 3>>& v) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& a : v) j.push_back(to_json_value(a));
  return j;
}

// Calls f(key, field) for every config key (weights_format/SPEC.md): the one list that
// parse_config reads and config_to_json writes. C is Config or const Config.
template <class C, class F>
void for_each_key(C& c, F&& f) {
  f("format_version", c.format_version);
  f("input_height", c.input_height);
  f("input_width", c.input_width);
  f("rgb_mean", c.rgb_mean);
  f("rgb_std", c.rgb_std);
  f("min_depth", c.min_depth);
  f("max_depth", c.max_depth);
  f("tasks", c.tasks);
  f("seg_class_names", c.seg_class_names);
  f("pose_num_joints", c.pose_num_joints);
  f("pose_top_k", c.pose_top_k);
  f("pose_joint_threshold", c.pose_joint_threshold);
  f("pose_snap_ratio", c.pose_snap_ratio);
  f("pose_score_threshold", c.pose_score_threshold);
  f("output_stride", c.output_stride);
  f("num_points", c.num_points);
  f("use_color", c.use_color);
  f("use_height", c.use_height);
  f("semantic_fusion", c.semantic_fusion);
  f("det_class_names", c.det_class_names);
  f("det_mean_sizes", c.det_mean_sizes);
  f("num_heading_bin", c.num_heading_bin);
  f("num_proposal", c.num_proposal);
  f("det_objectness_threshold", c.det_objectness_threshold);
  f("det_nms_iou", c.det_nms_iou);
  f("det_min_points_in_box", c.det_min_points_in_box);
}

}  // namespace

Config parse_config(const std::string& json_text, const std::string& source) {
  nlohmann::json j = parse_json_strict(json_text.data(), json_text.size(), source, "config");
  if (!j.is_object()) throw WeightsError(source + ": config is not a JSON object");
  ConfigReader r(j, source);
  Config c;

  // The version and the required key first: a file of another version or without tasks fails
  // on that, not on a key whose meaning may have changed.
  r.get("format_version", &c.format_version);
  if (c.format_version != 1)
    r.fail("format_version", "unsupported version " + std::to_string(c.format_version) + " (expected 1)");
  if (!r.find("tasks")) r.fail("tasks", "missing (required: the tasks whose tensors the file holds)");
  for_each_key(c, [&](const char* key, auto& field) { r.get(key, &field); });

  for (const char* k : {"input_height", "input_width"}) {
    int v = std::string(k) == "input_height" ? c.input_height : c.input_width;
    if (v <= 0 || v % 32 != 0) r.fail(k, "must be a positive multiple of 32, got " + std::to_string(v));
  }
  for (float s : c.rgb_std)
    if (!(s > 0)) r.fail("rgb_std", "values must be > 0");
  if (!(c.min_depth > 0)) r.fail("min_depth", "must be > 0");
  if (!(c.max_depth > c.min_depth)) r.fail("max_depth", "must be > min_depth");

  {
    static const std::set<std::string> known = {"depth", "seg", "pose", "det", "ego"};
    std::set<std::string> seen;
    for (const auto& t : c.tasks) {
      if (!known.count(t)) r.fail("tasks", "unknown task '" + t + "' (known: depth, seg, pose, det, ego)");
      if (!seen.insert(t).second) r.fail("tasks", "task '" + t + "' listed twice");
    }
  }

  if (c.seg_class_names.empty()) r.fail("seg_class_names", "must not be empty");

  if (c.pose_num_joints <= 0) r.fail("pose_num_joints", "must be > 0");
  if (c.pose_top_k <= 0) r.fail("pose_top_k", "must be > 0");
  if (c.pose_snap_ratio < 0) r.fail("pose_snap_ratio", "must be >= 0");
  if (c.output_stride <= 0) r.fail("output_stride", "must be > 0");

  if (c.num_points <= 0) r.fail("num_points", "must be > 0");
  if (c.det_class_names.empty()) r.fail("det_class_names", "must not be empty");
  if (c.det_mean_sizes.size() != c.det_class_names.size())
    r.fail("det_mean_sizes", "has " + std::to_string(c.det_mean_sizes.size()) + " entries for " +
                                 std::to_string(c.det_class_names.size()) + " det_class_names");
  for (const auto& s : c.det_mean_sizes)
    if (!(s[0] > 0 && s[1] > 0 && s[2] > 0)) r.fail("det_mean_sizes", "sizes must be > 0");
  if (c.num_heading_bin <= 0) r.fail("num_heading_bin", "must be > 0");
  if (c.num_proposal <= 0) r.fail("num_proposal", "must be > 0");
  if (!(c.det_nms_iou >= 0 && c.det_nms_iou <= 1)) r.fail("det_nms_iou", "must be in [0, 1]");
  if (c.det_min_points_in_box < 0) r.fail("det_min_points_in_box", "must be >= 0");
  return c;
}

std::string config_to_json(const Config& c) {
  nlohmann::json j = nlohmann::json::object();
  for_each_key(c, [&](const char* key, const auto& field) { j[key] = to_json_value(field); });
  return j.dump(2);
}

}  // namespace mmism
