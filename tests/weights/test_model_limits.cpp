// Load-time limits (src/weights/model_limits.h): non-finite tensors named, config values beyond
// what the model can run refused with the key named, the memory estimate against its cap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "src/weights/config.h"
#include "src/weights/describe.h"
#include "src/weights/model_limits.h"
#include "src/weights/weights_file.h"
#include "weights_builder.h"

namespace mmism {
namespace {

template <class F>
std::string error_of(F fn) {
  try {
    fn();
  } catch (const WeightsError& e) {
    return e.what();
  }
  return "";
}

WeightsFile open_parts(const test::FileParts& p) {
  const std::vector<uint8_t> b = p.bytes();
  return WeightsFile::from_memory(b.data(), b.size(), "hostile.safetensors");
}

TEST(ModelLimits, NonFiniteTensorsAreNamedInEveryDtype) {
  EXPECT_EQ(error_of([] { check_tensors_finite(open_parts(test::base_parts())); }), "");
  {
    test::FileParts p = test::base_parts();  // conv.weight F32 element 4 = NaN
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&p.data[6 + 4 * 4], &nan, 4);
    const std::string e = error_of([&] { check_tensors_finite(open_parts(p)); });
    EXPECT_NE(e.find("hostile.safetensors: tensor 'conv.weight': element 4 of 6 is NaN or infinite"),
              std::string::npos) << e;
  }
  {
    test::FileParts p = test::base_parts();  // conv.bias F16 element 1 = -inf (0xfc00)
    p.data[2] = 0x00;
    p.data[3] = static_cast<char>(0xfc);
    EXPECT_NE(error_of([&] { check_tensors_finite(open_parts(p)); }).find("tensor 'conv.bias': element 1"),
              std::string::npos);
  }
  {
    test::FileParts p = test::base_parts();  // bn.scale BF16 = NaN (0x7fc0)
    p.data[4] = static_cast<char>(0xc0);
    p.data[5] = 0x7f;
    EXPECT_NE(error_of([&] { check_tensors_finite(open_parts(p)); }).find("tensor 'bn.scale': element 0"),
              std::string::npos);
  }
  // The Python writer's golden file stores Inf and NaN on purpose (the reader returns them).
  const std::string e = error_of([] {
    check_tensors_finite(WeightsFile::open(MMISM_GOLDEN_DIR "/weights_files/rt_BF16.safetensors"));
  });
  EXPECT_NE(e.find("tensor 'head_depth.values'"), std::string::npos) << e;
  // `mmism info` says so too.
  const std::string d =
      describe_weights(WeightsFile::open(MMISM_GOLDEN_DIR "/weights_files/rt_BF16.safetensors"));
  EXPECT_NE(d.find("loadable:   NO: "), std::string::npos) << d;
  EXPECT_NE(d.find("tensor 'head_depth.values'"), std::string::npos) << d;
}

std::string config_error(const std::string& extra) {
  const std::string json = R"({"tasks":["depth","seg","pose","det","ego"])" + extra + "}";
  return error_of([&] { check_config_runnable(parse_config(json, "cfg.safetensors"), "cfg.safetensors"); });
}

TEST(ModelLimits, ConfigValuesBeyondWhatTheModelRunsNameTheKey) {
  EXPECT_EQ(config_error(""), "");
  const std::pair<const char*, const char*> cases[] = {
      {R"(,"num_points":2147483647)", "'num_points'"},
      {R"(,"num_proposal":100000000)", "'num_proposal'"},
      {R"(,"input_width":6400,"input_height":4800)", "'input_height'"},
      {R"(,"min_depth":1e-30)", "'min_depth'"},
      {R"(,"max_depth":3e38)", "'max_depth'"},
      {R"(,"rgb_std":[0.2,1e-38,0.2])", "'rgb_std'"},
      {R"(,"rgb_mean":[0.2,1e30,0.2])", "'rgb_mean'"},
      {R"(,"pose_num_joints":5)", "'pose_num_joints'"},
      {R"(,"pose_top_k":1000000)", "'pose_top_k'"},
      {R"(,"pose_score_threshold":7)", "'pose_score_threshold'"},
      {R"(,"det_objectness_threshold":-1)", "'det_objectness_threshold'"},
      {R"(,"det_min_points_in_box":30000)", "'det_min_points_in_box'"},
      {R"(,"num_heading_bin":100000)", "'num_heading_bin'"},
  };
  for (const auto& c : cases) {
    const std::string e = config_error(c.first);
    EXPECT_NE(e.find("cfg.safetensors: config key " + std::string(c.second)), std::string::npos)
        << c.first << " -> '" << e << "'";
  }
}

TEST(ModelLimits, MemoryEstimateRefusedAboveTheCallersCap) {
  const Config def = parse_config(R"({"tasks":["depth","seg","pose","det","ego"]})", "x");
  // The default model runs in a few hundred MB at most.
  EXPECT_LT(estimate_run_bytes(def, 50u << 20), int64_t(512) << 20);
  EXPECT_EQ(error_of([&] { check_memory_estimate(def, 50u << 20, 4096, "x"); }), "");
  const Config big = parse_config(R"({"tasks":["depth","det"],"input_width":4096,"input_height":3072})", "big.safetensors");
  const std::string e = error_of([&] { check_memory_estimate(big, 50u << 20, 4096, "big.safetensors"); });
  EXPECT_NE(e.find("big.safetensors: a run with this config (input 4096x3072"), std::string::npos) << e;
  EXPECT_NE(e.find("above the limit of 4096 MB"), std::string::npos) << e;
  EXPECT_EQ(error_of([&] { check_memory_estimate(big, 50u << 20, 1 << 20, "x"); }), "");  // raised
  EXPECT_EQ(error_of([&] { check_memory_estimate(big, 50u << 20, 0, "x"); }), "");        // no limit
}

}  // namespace
}  // namespace mmism
