// Python writer -> C++ reader: values stored as F32 / F16 / BF16 come back as the float32 values
// numpy (F32, F16) and torch (BF16) give, bit for bit; checksums equal Python's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "src/runtime/npy.h"
#include "src/weights/config.h"
#include "src/weights/float_convert.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace {

const std::string kDir = MMISM_GOLDEN_DIR "/weights_files";

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, ValuesEqualNumpyConversions) {
  const std::string dt = GetParam();
  WeightsFile w = WeightsFile::open(kDir + "/rt_" + dt + ".safetensors");
  ASSERT_EQ(w.tensor_count(), 5u);
  for (const std::string& name : w.names()) {
    SCOPED_TRACE(dt + " " + name);
    NpyArray exp = read_npy(kDir + "/exp_" + dt + "__" + name + ".npy");
    ASSERT_EQ(exp.dtype, "<f4");
    const TensorEntry& e = w.entry(name);
    EXPECT_EQ(e.shape, exp.shape);
    EXPECT_EQ(e.dtype, name.rfind("neck.", 0) == 0 ? DType::F32
                       : dt == "F16"               ? DType::F16
                       : dt == "BF16"              ? DType::BF16
                                                   : DType::F32);
    std::vector<float> got = w.floats(name, exp.shape);
    Tensor t = w.tensor(name);
    ASSERT_EQ(int64_t(got.size()), exp.numel());
    ASSERT_EQ(t.numel(), exp.numel());
    int mismatches = 0;
    for (int64_t i = 0; i < exp.numel(); ++i) {
      float want;
      std::memcpy(&want, exp.bytes.data() + 4 * i, 4);
      bool same = std::isnan(want) ? std::isnan(got[i]) : bits(want) == bits(got[i]);
      if (!same && mismatches++ < 10)
        ADD_FAILURE() << "element " << i << ": want " << want << " (0x" << std::hex << bits(want) << "), got "
                      << got[i] << " (0x" << bits(got[i]) << ")";
      EXPECT_EQ(bits(t[i]), bits(got[i]));
    }
    EXPECT_EQ(mismatches, 0);
  }
}

TEST_P(RoundTrip, MetadataConfigAndChecksumAgreeWithPython) {
  const std::string dt = GetParam();
  const std::string path = kDir + "/rt_" + dt + ".safetensors";
  WeightsFile w = WeightsFile::open(path);
  nlohmann::json sums;
  std::ifstream(kDir + "/checksums.json") >> sums;
  EXPECT_EQ(w.checksum(), sums.at("rt_" + dt + ".safetensors").get<std::string>());
  EXPECT_EQ(w.metadata().at("selftest"), "1");
  EXPECT_TRUE(w.has_prefix("selftest."));
  Config c = parse_config(w.config_json(), w.source());
  EXPECT_EQ(c.tasks, (std::vector<std::string>{"depth", "seg"}));
  EXPECT_EQ(c.pose_top_k, 50);
  EXPECT_FALSE(c.use_color);
  EXPECT_EQ(c.point_feature_dim(), 1);
  EXPECT_EQ(c.max_depth, 10.f);
}

INSTANTIATE_TEST_SUITE_P(Dtypes, RoundTrip, ::testing::Values("F32", "F16", "BF16"));

// Every one of the 65536 F16 and BF16 bit patterns, against the definition of the formats.
TEST(FloatConvert, AllHalfPatterns) {
  for (uint32_t h = 0; h < 65536; ++h) {
    const int sign = (h >> 15) ? -1 : 1, exp = (h >> 10) & 31, mant = h & 1023;
    float want;
    if (exp == 31) want = mant ? NAN : sign * INFINITY;
    else if (exp == 0) want = sign * std::ldexp(float(mant), -24);
    else want = sign * std::ldexp(float(1024 + mant), exp - 25);
    float got = half_to_float(uint16_t(h));
    if (std::isnan(want)) {
      ASSERT_TRUE(std::isnan(got)) << h;
      ASSERT_EQ(bits(got), ((h & 0x8000u) << 16) | 0x7f800000u | (uint32_t(mant) << 13)) << h;  // payload kept
    } else {
      ASSERT_EQ(bits(got), bits(want)) << h;  // includes -0
    }
    ASSERT_EQ(bits(bf16_to_float(uint16_t(h))), h << 16);
  }
}

TEST(FloatConvert, UnalignedSource) {
  alignas(8) uint8_t buf[16] = {};
  float v[3] = {1.5f, -2.f, 3.25f};
  std::memcpy(buf + 1, v, 12);
  float out[3];
  convert_to_float(DType::F32, buf + 1, 3, out);
  EXPECT_EQ(out[0], 1.5f);
  EXPECT_EQ(out[2], 3.25f);
}

}  // namespace
}  // namespace mmism
