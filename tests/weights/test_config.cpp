// parse_config: defaults, every key's type check, required keys, ranges, and the JSON printer.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include <nlohmann/json.hpp>

#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace {

std::string error_of(const std::string& json) {
  try {
    parse_config(json, "cfg.safetensors");
  } catch (const WeightsError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsWhenOnlyTasksGiven) {
  Config c = parse_config(R"({"tasks":["depth","det"]})", "x");
  Config d;
  EXPECT_EQ(c.format_version, 1);
  EXPECT_EQ(c.input_height, 192);
  EXPECT_EQ(c.input_width, 256);
  EXPECT_EQ(c.rgb_mean, d.rgb_mean);
  EXPECT_EQ(c.rgb_std[2], 0.225f);
  EXPECT_EQ(c.min_depth, 0.1f);
  EXPECT_EQ(c.max_depth, 10.f);
  EXPECT_EQ(c.tasks, (std::vector<std::string>{"depth", "det"}));
  EXPECT_TRUE(c.has_task("det"));
  EXPECT_FALSE(c.has_task("seg"));
  ASSERT_EQ(c.seg_class_names.size(), 150u);
  EXPECT_EQ(c.seg_class_names[0], "wall");
  EXPECT_EQ(c.seg_class_names[7], "bed");
  EXPECT_EQ(c.seg_class_names[149], "flag");
  EXPECT_EQ(c.pose_num_joints, 17);
  EXPECT_EQ(c.pose_top_k, 100);
  EXPECT_EQ(c.pose_joint_threshold, 0.1f);
  EXPECT_EQ(c.pose_snap_ratio, 0.3f);
  EXPECT_EQ(c.pose_score_threshold, 0.1f);
  EXPECT_EQ(c.output_stride, 4);
  EXPECT_EQ(c.num_points, 20000);
  EXPECT_TRUE(c.use_color && c.use_height && c.semantic_fusion);
  EXPECT_EQ(c.point_feature_dim(), 4);
  ASSERT_EQ(c.det_class_names.size(), 17u);
  EXPECT_EQ(c.det_class_names[0], "cabinet");
  EXPECT_EQ(c.det_class_names[15], "tv_monitor");
  EXPECT_EQ(c.det_class_names[16], "sofa");
  ASSERT_EQ(c.det_mean_sizes.size(), 17u);
  EXPECT_EQ(c.det_mean_sizes[4], (std::array<float, 3>{2.134f, 1.549f, .637f}));  // bed
  EXPECT_EQ(c.det_mean_sizes[16], (std::array<float, 3>{1.003f, 1.603f, .814f}));  // sofa
  EXPECT_EQ(c.num_heading_bin, 12);
  EXPECT_EQ(c.num_proposal, 256);
  EXPECT_EQ(c.det_objectness_threshold, 0.05f);
  EXPECT_EQ(c.det_nms_iou, 0.25f);
  EXPECT_EQ(c.det_min_points_in_box, 5);
  // The default-constructed Config is the same as the parsed defaults.
  EXPECT_EQ(d.seg_class_names, c.seg_class_names);
  EXPECT_EQ(d.det_mean_sizes, c.det_mean_sizes);
}

TEST(Config, EveryKeyIsRead) {
  nlohmann::json j = {
      {"format_version", 1}, {"input_height", 96}, {"input_width", 128},
      {"rgb_mean", {0.5, 0.5, 0.5}}, {"rgb_std", {0.25, 0.25, 0.5}}, {"min_depth", 0.2}, {"max_depth", 8},
      {"tasks", {"seg", "pose", "ego"}}, {"seg_class_names", {"a", "b"}}, {"pose_num_joints", 5},
      {"pose_top_k", 7}, {"pose_joint_threshold", 0.2}, {"pose_snap_ratio", 0.5},
      {"pose_score_threshold", 0.3}, {"output_stride", 8}, {"num_points", 1000}, {"use_color", false},
      {"use_height", false}, {"semantic_fusion", false}, {"det_class_names", {"x", "y"}},
      {"det_mean_sizes", {{1, 2, 3}, {0.5, 0.5, 0.5}}}, {"num_heading_bin", 4}, {"num_proposal", 64},
      {"det_objectness_threshold", 0.5}, {"det_nms_iou", 0.1}, {"det_min_points_in_box", 0},
      {"an_unknown_key", "ignored"}};
  Config c = parse_config(j.dump(), "x");
  EXPECT_EQ(c.input_height, 96);
  EXPECT_EQ(c.input_width, 128);
  EXPECT_EQ(c.rgb_mean[0], 0.5f);
  EXPECT_EQ(c.rgb_std[2], 0.5f);
  EXPECT_EQ(c.min_depth, 0.2f);
  EXPECT_EQ(c.max_depth, 8.f);  // an integer is a valid float
  EXPECT_EQ(c.tasks, (std::vector<std::string>{"seg", "pose", "ego"}));
  EXPECT_EQ(c.seg_class_names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(c.pose_num_joints, 5);
  EXPECT_EQ(c.pose_top_k, 7);
  EXPECT_EQ(c.pose_joint_threshold, 0.2f);
  EXPECT_EQ(c.pose_snap_ratio, 0.5f);
  EXPECT_EQ(c.pose_score_threshold, 0.3f);
  EXPECT_EQ(c.output_stride, 8);
  EXPECT_EQ(c.num_points, 1000);
  EXPECT_FALSE(c.use_color || c.use_height || c.semantic_fusion);
  EXPECT_EQ(c.point_feature_dim(), 0);
  EXPECT_EQ(c.det_class_names, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(c.det_mean_sizes[0], (std::array<float, 3>{1, 2, 3}));
  EXPECT_EQ(c.num_heading_bin, 4);
  EXPECT_EQ(c.num_proposal, 64);
  EXPECT_EQ(c.det_objectness_threshold, 0.5f);
  EXPECT_EQ(c.det_nms_iou, 0.1f);
  EXPECT_EQ(c.det_min_points_in_box, 0);
  // Printed and parsed back: the same values.
  Config back = parse_config(config_to_json(c), "y");
  EXPECT_EQ(config_to_json(back), config_to_json(c));
  EXPECT_EQ(back.det_mean_sizes, c.det_mean_sizes);
  EXPECT_EQ(back.pose_snap_ratio, c.pose_snap_ratio);
}

TEST(Config, ToJsonPrintsShortFloats) {
  std::string s = config_to_json(Config{});
  EXPECT_NE(s.find("0.485"), std::string::npos);
  EXPECT_EQ(s.find("0.48500001"), std::string::npos) << s.substr(0, 400);
  EXPECT_EQ(parse_config(s, "z").rgb_mean, Config{}.rgb_mean);
}

// The reference model's default config (tools/mmism_ref/config.py, what tools/export.py writes)
// parses and equals the C++ defaults key for key.
TEST(Config, ReferenceDefaultConfigEqualsCppDefaults) {
  std::ifstream f(MMISM_GOLDEN_DIR "/weights_files/reference_default_config.json");
  if (!f) GTEST_SKIP() << "tools/mmism_ref not importable (see golden_weights_files output)";
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Config ref = parse_config(text, "reference_default_config.json");
  Config d;
  d.tasks = ref.tasks;
  EXPECT_EQ(config_to_json(ref), config_to_json(d));
  EXPECT_EQ(ref.seg_class_names, d.seg_class_names);
  EXPECT_EQ(ref.det_class_names, d.det_class_names);
  EXPECT_EQ(ref.det_mean_sizes, d.det_mean_sizes);
  EXPECT_EQ(ref.tasks, (std::vector<std::string>{"depth", "seg", "pose", "det", "ego"}));
}

TEST(Config, MissingRequiredKey) {
  std::string m = error_of(R"({"input_height":192})");
  EXPECT_NE(m.find("cfg.safetensors"), std::string::npos) << m;
  EXPECT_NE(m.find("'tasks'"), std::string::npos) << m;
  EXPECT_NE(m.find("missing"), std::string::npos) << m;
}

struct Bad {
  std::string key, value, problem;
};

TEST(Config, WrongTypesAndRangesNameFileAndKey) {
  const std::vector<Bad> bad = {
      {"format_version", "\"1\"", "expected an integer, got a string"},
      {"format_version", "2", "unsupported version"},
      {"input_height", "192.0", "expected an integer, got a float"},
      {"input_height", "true", "expected an integer, got a bool"},
      {"input_height", "100", "multiple of 32"},
      {"input_width", "-256", "multiple of 32"},
      {"input_width", "4294967296", "out of range"},
      {"rgb_mean", "[0.5, 0.5]", "3 numbers"},
      {"rgb_mean", "0.5", "3 numbers"},
      {"rgb_mean", "[0.5, \"a\", 0.5]", "expected a number"},
      {"rgb_std", "[0.2, 0, 0.2]", "> 0"},
      {"min_depth", "\"0.1\"", "expected a number, got a string"},
      {"min_depth", "0", "> 0"},
      {"max_depth", "0.05", "> min_depth"},
      {"max_depth", "1e39", "not finite in float32"},
      {"max_depth", "null", "expected a number, got null"},
      {"tasks", "\"depth\"", "expected an array of strings"},
      {"tasks", "[1]", "expected an array of strings"},
      {"tasks", "[\"depth\",\"segmentation\"]", "unknown task 'segmentation'"},
      {"tasks", "[\"depth\",\"depth\"]", "listed twice"},
      {"seg_class_names", "[]", "must not be empty"},
      {"seg_class_names", "{\"a\":1}", "expected an array of strings, got an object"},
      {"pose_num_joints", "0", "> 0"},
      {"pose_top_k", "-1", "> 0"},
      {"pose_joint_threshold", "[0.1]", "expected a number"},
      {"pose_snap_ratio", "-0.1", ">= 0"},
      {"pose_score_threshold", "false", "expected a number, got a bool"},
      {"output_stride", "0", "> 0"},
      {"num_points", "20000.5", "expected an integer"},
      {"num_points", "0", "> 0"},
      {"use_color", "1", "expected a bool, got an integer"},
      {"use_height", "\"true\"", "expected a bool"},
      {"semantic_fusion", "null", "expected a bool"},
      {"det_class_names", "[\"a\", null]", "expected an array of strings"},
      {"det_class_names", "[\"a\"]", "det_mean_sizes"},  // 17 default sizes for 1 class
      {"det_mean_sizes", "[[1,2,3]]", "1 entries for 17"},
      {"det_mean_sizes", "[1,2,3]", "3 numbers"},
      {"num_heading_bin", "0", "> 0"},
      {"num_proposal", "\"256\"", "expected an integer"},
      {"det_objectness_threshold", "\"x\"", "expected a number"},
      {"det_nms_iou", "1.5", "in [0, 1]"},
      {"det_min_points_in_box", "-1", ">= 0"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.key + " = " + b.value);
    std::string json = b.key == "tasks" ? "{\"tasks\":" + b.value + "}"
                                        : "{\"tasks\":[\"depth\"],\"" + b.key + "\":" + b.value + "}";
    std::string m = error_of(json);
    ASSERT_FALSE(m.empty()) << "accepted";
    EXPECT_EQ(m.rfind("cfg.safetensors: ", 0), 0u) << m;
    const std::string key = b.key == "det_class_names" && b.problem == "det_mean_sizes" ? "det_mean_sizes" : b.key;
    EXPECT_NE(m.find("config key '" + key + "'"), std::string::npos) << m;
    EXPECT_NE(m.find(b.problem), std::string::npos) << m;
  }
}

TEST(Config, MalformedJson) {
  EXPECT_NE(error_of("").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of("[1]").find("not a JSON object"), std::string::npos);
  EXPECT_NE(error_of(R"({"tasks":["depth"],"tasks":["seg"]})").find("'tasks' twice"), std::string::npos);
  EXPECT_NE(error_of(R"({"tasks":["depth"]} trailing)").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(R"({"tasks":["depth"], "max_depth": NaN})").find("not valid JSON"), std::string::npos);
}

}  // namespace
}  // namespace mmism
