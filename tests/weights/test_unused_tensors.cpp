// Every tensor of a weights file must be read by some module, and every bias a layer has must be
// there: a file with a tensor no module consumed, or without a bias the layer needs, is an error
// naming the file and the tensor (docs/interfaces.md, weights file). Files from
// tests/weights/make_unused_files.py.
#include <gtest/gtest.h>

#include <string>

#include <mmism/mmism.h>
#include "src/weights/weights_file.h"
#include "tests/weights/weights_builder.h"

namespace mmism {
namespace {

std::string golden(const std::string& name) {
  return std::string(MMISM_GOLDEN_DIR) + "/unused_tensors/" + name;
}

// The message of the mmism::Error that loading `name` throws ("" when it loads).
std::string load_error(const std::string& name) {
  try {
    Model::load(golden(name));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(UsedTensors, ReaderNamesTheTensorsNobodyRead) {
  const auto bytes = test::base_parts().bytes();  // bn.scale, conv.bias, conv.weight
  WeightsFile w = WeightsFile::from_memory(bytes.data(), bytes.size(), "crafted.safetensors");
  (void)w.floats("conv.weight");
  try {
    w.check_all_used();
    FAIL() << "two tensors were never read";
  } catch (const WeightsError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("crafted.safetensors"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bn.scale"), std::string::npos) << msg;
    EXPECT_NE(msg.find("conv.bias"), std::string::npos) << msg;
  }
  WeightsFile copy = w;  // copies share the record: reading through one counts for all
  (void)copy.tensor("bn.scale");
  (void)w.floats("conv.bias", {2});
  EXPECT_NO_THROW(w.check_all_used());
}

TEST(UsedTensors, ExportedFileLoads) { EXPECT_EQ(load_error("base.safetensors"), ""); }

TEST(UsedTensors, TensorNoModuleReadsIsAnError) {
  const std::string msg = load_error("extra_tensor.safetensors");
  EXPECT_NE(msg.find("extra_tensor.safetensors"), std::string::npos) << msg;
  EXPECT_NE(msg.find("head_depth.extra_scale"), std::string::npos) << msg;
}

TEST(UsedTensors, BiasTheLayerDoesNotHaveIsAnError) {
  const std::string msg = load_error("unexpected_bias.safetensors");
  EXPECT_NE(msg.find("unexpected_bias.safetensors"), std::string::npos) << msg;
  EXPECT_NE(msg.find("backbone_rgb.stem.0.bias"), std::string::npos) << msg;
}

TEST(UsedTensors, MissingBiasIsAnError) {
  const std::string msg = load_error("missing_bias.safetensors");
  EXPECT_NE(msg.find("missing_bias.safetensors"), std::string::npos) << msg;
  EXPECT_NE(msg.find("head_depth.dispconv0.conv.bias"), std::string::npos) << msg;
}

}  // namespace
}  // namespace mmism
