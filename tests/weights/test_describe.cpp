// describe_weights (`mmism info`): the facts it must show, and its error on a bad config.
#include <gtest/gtest.h>

#include "src/weights/describe.h"
#include "tests/weights/weights_builder.h"

namespace mmism {
namespace {

using test::base_parts;
using test::entry_json;
using test::metadata_json;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(Describe, ShowsTasksCountsDtypesChecksumAndConfig) {
  auto p = base_parts();
  p.entries.push_back({"selftest.empty", entry_json("F32", "[0]", 30, 30)});
  auto b = p.bytes();
  WeightsFile w = WeightsFile::from_memory(b.data(), b.size(), "info.safetensors");
  std::string d = describe_weights(w);
  EXPECT_TRUE(has(d, "info.safetensors")) << d;
  EXPECT_TRUE(has(d, w.checksum())) << d;
  EXPECT_TRUE(has(d, std::to_string(b.size()) + " bytes")) << d;
  EXPECT_TRUE(has(d, "tensors:    4 (3 model, 1 self-test), 9 parameters")) << d;
  EXPECT_TRUE(has(d, "F32:  1 tensors, 6 values")) << d;
  EXPECT_TRUE(has(d, "F16:  1 tensors, 2 values")) << d;
  EXPECT_TRUE(has(d, "BF16: 1 tensors, 1 values")) << d;
  EXPECT_TRUE(has(d, "tasks:      depth")) << d;
  // The base file has none of the depth task's tensors.
  EXPECT_TRUE(has(d, "depth: MISSING tensors under backbone_rgb. backbone_spd. head_depth.")) << d;
  EXPECT_TRUE(has(d, "selftest:   yes (1 tensors)")) << d;
  EXPECT_TRUE(has(d, "\n  num_points: 20000\n")) << d;
  EXPECT_TRUE(has(d, "\n  det_mean_sizes: [[0.505,0.999,1.014],")) << d;
}

TEST(Describe, TaskPrefixesFollowTheSpec) {
  Config c;
  EXPECT_EQ(task_prefixes("seg", c), (std::vector<std::string>{"backbone_rgb.", "neck.", "head_seg."}));
  EXPECT_EQ(task_prefixes("det", c),
            (std::vector<std::string>{"backbone_rgb.", "backbone_spd.", "head_depth.", "neck.", "head_seg.",
                                      "backbone_pc.", "fusion.", "vgen.", "pnet."}));
  c.semantic_fusion = false;
  EXPECT_EQ(task_prefixes("det", c), (std::vector<std::string>{"backbone_rgb.", "backbone_spd.", "head_depth.",
                                                               "backbone_pc.", "vgen.", "pnet."}));
}

TEST(Describe, BadConfigIsAWeightsError) {
  auto p = base_parts();
  p.metadata = metadata_json("mmism", "1", R"({"tasks":["depth"],"num_points":"many"})");
  auto b = p.bytes();
  WeightsFile w = WeightsFile::from_memory(b.data(), b.size(), "badcfg.safetensors");
  try {
    describe_weights(w);
    ADD_FAILURE();
  } catch (const WeightsError& e) {
    EXPECT_TRUE(has(e.what(), "badcfg.safetensors")) << e.what();
    EXPECT_TRUE(has(e.what(), "'num_points'")) << e.what();
  }
}

}  // namespace
}  // namespace mmism
