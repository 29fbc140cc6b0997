// The validating reader: a valid base file, a table of hostile files (each rule of
// weights_format/SPEC.md broken once), every truncation and seeded random bit flips.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "src/weights/config.h"
#include "src/weights/weights_file.h"
#include "tests/weights/weights_builder.h"

namespace mmism {
namespace {

using test::base_parts;
using test::entry_json;
using test::FileParts;
using test::metadata_json;

WeightsFile load(const FileParts& p, const std::string& name) {
  auto b = p.bytes();
  return WeightsFile::from_memory(b.data(), b.size(), name);
}

// Every way a file may be read: all tensors converted both ways, config parsed.
void read_everything(const WeightsFile& w) {
  for (const auto& n : w.names()) {
    std::vector<float> f = w.floats(n);
    Tensor t = w.tensor(n);
    ASSERT_EQ(int64_t(f.size()), t.numel());
  }
  (void)w.checksum();
}

TEST(WeightsReader, BaseFileLoads) {
  WeightsFile w = load(base_parts(), "base.safetensors");
  EXPECT_EQ(w.source(), "base.safetensors");
  EXPECT_EQ(w.tensor_count(), 3u);
  EXPECT_EQ(w.names(), (std::vector<std::string>{"bn.scale", "conv.bias", "conv.weight"}));
  EXPECT_TRUE(w.has("conv.bias"));
  EXPECT_FALSE(w.has("conv"));
  EXPECT_TRUE(w.has_prefix("conv."));
  EXPECT_TRUE(w.has_prefix("bn"));
  EXPECT_FALSE(w.has_prefix("neck."));
  EXPECT_FALSE(w.has_prefix("conv.weightx"));
  EXPECT_EQ(w.floats("conv.bias"), (std::vector<float>{1.f, -2.f}));
  EXPECT_EQ(w.floats("bn.scale"), (std::vector<float>{0.5f}));
  EXPECT_EQ(w.floats("conv.weight", {2, 3}), (std::vector<float>{0, 1, 2, 3, 4, 5}));
  Tensor t = w.tensor("conv.weight");
  EXPECT_EQ(t.shape(), (Shape{2, 3}));
  EXPECT_EQ(t[5], 5.f);
  Tensor s = w.tensor("bn.scale");
  EXPECT_EQ(s.shape(), Shape{});
  EXPECT_EQ(s.numel(), 1);
  EXPECT_EQ(w.entry("conv.bias").dtype, DType::F16);
  EXPECT_EQ(w.entry("conv.weight").begin, 6u);
  EXPECT_EQ(w.config_json(), R"({"tasks":["depth"]})");
  EXPECT_EQ(w.metadata().at("format"), "mmism");
  EXPECT_EQ(w.file_size(), base_parts().bytes().size());
  Config c = parse_config(w.config_json(), w.source());
  EXPECT_EQ(c.tasks, std::vector<std::string>{"depth"});
}

TEST(WeightsReader, AccessorErrorsNameFileAndTensor) {
  WeightsFile w = load(base_parts(), "acc.safetensors");
  auto expect_error = [](const std::function<void()>& f, const std::vector<std::string>& parts) {
    try {
      f();
      ADD_FAILURE() << "no exception";
    } catch (const WeightsError& e) {
      for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  expect_error([&] { w.entry("missing.weight"); }, {"acc.safetensors", "missing.weight"});
  expect_error([&] { w.floats("missing.weight"); }, {"acc.safetensors", "missing.weight"});
  expect_error([&] { w.tensor("missing.weight"); }, {"acc.safetensors", "missing.weight"});
  expect_error([&] { w.floats("conv.weight", {3, 2}); }, {"acc.safetensors", "conv.weight", "[2, 3]", "[3, 2]"});
}

TEST(WeightsReader, ChecksumIsFnv1a64OfTheWholeFile) {
  // FNV-1a 64 test vectors: "" -> cbf29ce484222325, "a" -> af63dc4c8601ec8c.
  FileParts p = base_parts();
  auto b = p.bytes();
  uint64_t h = 0xcbf29ce484222325ull;
  for (uint8_t c : b) h = (h ^ c) * 0x100000001b3ull;
  char want[17];
  std::snprintf(want, sizeof want, "%016llx", (unsigned long long)h);
  WeightsFile w = WeightsFile::from_memory(b.data(), b.size(), "x");
  EXPECT_EQ(w.checksum(), want);
  EXPECT_EQ(w.checksum().size(), 16u);
  b.back() ^= 1;  // a data byte: still a valid file, another checksum
  EXPECT_NE(WeightsFile::from_memory(b.data(), b.size(), "x").checksum(), want);
}

TEST(WeightsReader, OpenReadsFilesAndNamesMissingOnes) {
  auto dir = std::filesystem::temp_directory_path() / ("mmism_weights_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto path = (dir / "on_disk.safetensors").string();
  auto b = base_parts().bytes();
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
  WeightsFile w = WeightsFile::open(path);
  EXPECT_EQ(w.source(), path);
  EXPECT_EQ(w.floats("conv.bias"), (std::vector<float>{1.f, -2.f}));
  EXPECT_EQ(w.checksum(), WeightsFile::from_memory(b.data(), b.size()).checksum());
  // Copies share the buffer and stay valid after the original is gone.
  WeightsFile copy = w;
  w = WeightsFile::from_memory(b.data(), b.size());
  EXPECT_EQ(copy.floats("conv.weight")[5], 5.f);
  try {
    WeightsFile::open((dir / "nope.safetensors").string());
    ADD_FAILURE();
  } catch (const WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.safetensors"), std::string::npos);
  }
  try {  // a directory is not a weights file
    WeightsFile::open(dir.string());
    ADD_FAILURE();
  } catch (const WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

// ---- hostile files -----------------------------------------------------------------------

struct Hostile {
  std::string name;
  std::function<void(FileParts&)> mutate;
  std::string tensor;   // must appear in the message ("" = none)
  std::string problem;  // must appear in the message
};

void set_entry(FileParts& p, const std::string& name, const std::string& value) {
  for (auto& e : p.entries)
    if (e.first == name) e.second = value;
}

std::vector<Hostile> hostile_table() {
  const std::string cfg = R"({"tasks":["depth"]})";
  return {
      {"empty_file", [](FileParts&) {}, "", "too short"},  // emptied below
      {"header_over_cap", [](FileParts& p) { p.override_length = true; p.header_length = 100ull * 1024 * 1024 + 1; }, "", "100 MB"},
      {"header_len_huge", [](FileParts& p) { p.override_length = true; p.header_length = ~0ull; }, "", "100 MB"},
      {"header_past_eof", [](FileParts& p) { p.override_length = true; p.header_length = p.header_text().size() + p.data.size() + 1; }, "", "exceeds the file size"},
      {"header_not_json", [](FileParts& p) { p.raw_header = "{\"conv.weight\": nope}"; }, "", "not valid JSON"},
      {"header_trailing_garbage", [](FileParts& p) { p.raw_header = p.header_text() + " x"; }, "", "not valid JSON"},
      {"header_nul_padding", [](FileParts& p) { p.raw_header = p.header_text() + std::string(4, '\0'); }, "", "not valid JSON"},
      {"header_bad_utf8", [](FileParts& p) {
         std::string h = p.header_text();
         p.raw_header = h.replace(h.find("conv.weight"), 11, "conv.\xff");
       }, "", "not valid JSON"},
      {"header_nan_literal", [](FileParts& p) { set_entry(p, "conv.weight", R"({"dtype":"F32","shape":[NaN],"data_offsets":[6,30]})"); }, "", "not valid JSON"},
      {"header_lone_surrogate", [](FileParts& p) {
         std::string h = p.header_text();
         p.raw_header = h.replace(h.find("conv.weight"), 11, "conv.\\ud800");
       }, "", "not valid JSON"},
      {"header_number_overflow", [](FileParts& p) { set_entry(p, "conv.weight", R"({"dtype":"F32","shape":[1e400],"data_offsets":[6,30]})"); }, "", "not valid JSON"},
      {"config_nul_byte", [](FileParts& p) { p.metadata = metadata_json("mmism", "1", std::string("{\"tasks\":[\"depth\"]}\0", 20)); }, "", "config is not valid JSON"},
      {"header_nesting_33", [](FileParts& p) { set_entry(p, "conv.bias", std::string(32, '[') + std::string(32, ']')); }, "", "nests deeper than 32"},
      {"header_nesting_100k", [](FileParts& p) { p.raw_header = std::string(100000, '['); }, "", "nests deeper than 32"},
      {"header_is_array", [](FileParts& p) { p.raw_header = "[1,2,3]"; }, "", "not a JSON object"},
      {"header_empty_object", [](FileParts& p) { p.raw_header = "{}"; }, "", "__metadata__"},
      {"no_metadata", [](FileParts& p) { p.metadata = ""; }, "", "no __metadata__"},
      {"metadata_not_object", [](FileParts& p) { p.metadata = "[\"mmism\"]"; }, "", "__metadata__ is not an object"},
      {"metadata_value_not_string", [](FileParts& p) { p.metadata = R"({"format":"mmism","format_version":1,"config":"{}"})"; }, "", "'format_version' is not a string"},
      {"no_format", [cfg](FileParts& p) { p.metadata = nlohmann::json{{"format_version", "1"}, {"config", cfg}}.dump(); }, "", "no 'format'"},
      {"wrong_format", [cfg](FileParts& p) { p.metadata = metadata_json("pt", "1", cfg); }, "", "format is 'pt'"},
      {"no_format_version", [cfg](FileParts& p) { p.metadata = nlohmann::json{{"format", "mmism"}, {"config", cfg}}.dump(); }, "", "no 'format_version'"},
      {"unknown_format_version", [cfg](FileParts& p) { p.metadata = metadata_json("mmism", "2", cfg); }, "", "format_version '2'"},
      {"no_config", [](FileParts& p) { p.metadata = R"({"format":"mmism","format_version":"1"})"; }, "", "no 'config'"},
      {"config_not_json", [](FileParts& p) { p.metadata = metadata_json("mmism", "1", "{tasks: depth}"); }, "", "config is not valid JSON"},
      {"config_not_object", [](FileParts& p) { p.metadata = metadata_json("mmism", "1", "[\"depth\"]"); }, "", "config is not a JSON object"},
      {"config_duplicate_key", [](FileParts& p) { p.metadata = metadata_json("mmism", "1", R"({"tasks":["depth"],"tasks":["seg"]})"); }, "", "'tasks' twice"},
      {"metadata_duplicate_key", [](FileParts& p) { p.metadata = R"({"format":"mmism","format":"mmism","format_version":"1","config":"{}"})"; }, "", "'format' twice"},
      {"duplicate_tensor", [](FileParts& p) { p.entries.push_back({"conv.bias", entry_json("F16", "[2]", 0, 4)}); }, "", "'conv.bias' twice"},
      {"duplicate_metadata", [](FileParts& p) { p.entries.push_back({"__metadata__", p.metadata}); }, "", "'__metadata__' twice"},
      {"duplicate_field", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","dtype":"F32","shape":[2],"data_offsets":[0,4]})"); }, "", "'dtype' twice"},
      {"empty_tensor_name", [](FileParts& p) { p.entries[1].first = ""; }, "", "empty tensor name"},
      {"entry_not_object", [](FileParts& p) { set_entry(p, "conv.bias", "[0,4]"); }, "conv.bias", "not an object"},
      {"entry_unknown_field", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2],"data_offsets":[0,4],"stride":[1]})"); }, "conv.bias", "unknown field 'stride'"},
      {"no_dtype", [](FileParts& p) { set_entry(p, "conv.bias", R"({"shape":[2],"data_offsets":[0,4]})"); }, "conv.bias", "missing 'dtype'"},
      {"dtype_not_string", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2]", 0, 4).replace(9, 5, "16")); }, "conv.bias", "'dtype' is not a string"},
      {"unknown_dtype", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("I32", "[2,3]", 6, 30)); }, "conv.weight", "unknown dtype 'I32'"},
      {"lowercase_dtype", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("f32", "[2,3]", 6, 30)); }, "conv.weight", "unknown dtype 'f32'"},
      {"no_shape", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","data_offsets":[0,4]})"); }, "conv.bias", "missing 'shape'"},
      {"shape_not_array", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "2", 0, 4)); }, "conv.bias", "'shape' is not an array"},
      {"shape_negative", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[-2,-3]", 6, 30)); }, "conv.weight", "not a non-negative integer"},
      {"shape_float", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2.0]", 0, 4)); }, "conv.bias", "not a non-negative integer"},
      {"shape_bool", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[true,2]", 0, 4)); }, "conv.bias", "not a non-negative integer"},
      {"shape_string", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[\"2\"]", 0, 4)); }, "conv.bias", "not a non-negative integer"},
      {"shape_dim_too_large", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2147483648]", 0, 4)); }, "conv.bias", "too large"},
      {"shape_dim_2_64", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[18446744073709551616]", 0, 4)); }, "conv.bias", "not a non-negative integer"},
      {"shape_count_overflow", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2147483647,2147483647,2147483647]", 0, 4)); }, "conv.bias", "element count overflows"},
      {"shape_overflow_before_zero", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2147483647,2147483647,2147483647,0]", 0, 0)); }, "conv.bias", "element count overflows"},
      {"shape_bytes_overflow", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[2147483647,2147483647,2]", 6, 30)); }, "conv.weight", "byte size overflows"},
      {"no_offsets", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2]})"); }, "conv.bias", "missing 'data_offsets'"},
      {"offsets_one_value", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2],"data_offsets":[4]})"); }, "conv.bias", "[begin, end]"},
      {"offsets_three_values", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2],"data_offsets":[0,4,4]})"); }, "conv.bias", "[begin, end]"},
      {"offsets_negative", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2],"data_offsets":[-4,0]})"); }, "conv.bias", "not a non-negative integer"},
      {"offsets_float", [](FileParts& p) { set_entry(p, "conv.bias", R"({"dtype":"F16","shape":[2],"data_offsets":[0,4.0]})"); }, "conv.bias", "not a non-negative integer"},
      {"offsets_reversed", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F16", "[2]", 4, 0)); }, "conv.bias", "begin 4 > end 0"},
      {"size_mismatch_shape", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[2,2]", 6, 30)); }, "conv.weight", "needs 16 bytes"},
      {"size_mismatch_dtype", [](FileParts& p) { set_entry(p, "conv.bias", entry_json("F32", "[2]", 0, 4)); }, "conv.bias", "needs 8 bytes"},
      {"offset_beyond_data", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[2,3]", 16, 40)); }, "conv.weight", "beyond the data section"},
      {"offset_near_2_64", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[2,3]", 18446744073709551600ull, 18446744073709551600ull + 24 - 24)); }, "conv.weight", "needs 24 bytes"},
      {"offset_end_wraps", [](FileParts& p) { set_entry(p, "conv.weight", entry_json("F32", "[2,3]", 18446744073709551608ull, 18446744073709551615ull)); }, "conv.weight", "needs 24 bytes"},
      {"gap_at_start", [](FileParts& p) {
         set_entry(p, "conv.bias", entry_json("F16", "[1]", 2, 4));
       }, "conv.bias", "gap"},
      {"gap_in_middle", [](FileParts& p) {
         set_entry(p, "bn.scale", entry_json("BF16", "[]", 6, 8));
         set_entry(p, "conv.weight", entry_json("F32", "[2,3]", 8, 32));
         p.data += "xx";
       }, "bn.scale", "gap"},
      {"overlap", [](FileParts& p) { set_entry(p, "bn.scale", entry_json("BF16", "[]", 2, 4)); p.data.erase(0, 2); set_entry(p, "conv.weight", entry_json("F32", "[2,3]", 4, 28)); }, "bn.scale", "overlaps"},
      {"same_range_twice", [](FileParts& p) { p.entries.push_back({"conv.alias", entry_json("F16", "[2]", 0, 4)}); }, "conv", "overlaps"},
      {"trailing_bytes", [](FileParts& p) { p.data += "junk"; }, "", "trailing bytes"},
      {"truncated_data", [](FileParts& p) { p.data.pop_back(); }, "conv.weight", "beyond the data section"},
      {"no_data_at_all", [](FileParts& p) { p.data.clear(); }, "", "beyond the data section"},
  };
}

std::string write_case(const std::string& dir, const std::string& name, const std::vector<uint8_t>& b) {
  std::string path = dir + "/" + name + ".safetensors";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
  return path;
}

// Cases for the Python reader's cross-check (tests/weights/check_python_reader.py).
const std::string kCaseDir = MMISM_BINARY_DIR "/weights_cases";

TEST(WeightsReader, HostileFilesAreRejectedWithClearMessages) {
  std::filesystem::create_directories(kCaseDir);
  nlohmann::json manifest = nlohmann::json::array();
  auto tbl = hostile_table();
  for (const Hostile& h : tbl) {
    SCOPED_TRACE(h.name);
    FileParts p = base_parts();
    h.mutate(p);
    std::vector<uint8_t> b = p.bytes();
    if (h.name == "empty_file") b.clear();
    const std::string src = "hostile_" + h.name + ".safetensors";
    bool threw = false;
    try {
      WeightsFile::from_memory(b.data(), b.size(), src);
    } catch (const WeightsError& e) {
      threw = true;
      std::string m = e.what();
      EXPECT_EQ(m.rfind(src + ": ", 0), 0u) << m;
      if (!h.tensor.empty()) EXPECT_NE(m.find("'" + h.tensor), std::string::npos) << m;
      EXPECT_NE(m.find(h.problem), std::string::npos) << m;
    }
    EXPECT_TRUE(threw) << "accepted";
    write_case(kCaseDir, "hostile_" + h.name, b);
    manifest.push_back({{"file", "hostile_" + h.name + ".safetensors"}, {"valid", false},
                        {"tensor", h.tensor}, {"problem", h.problem}});
  }
  // Short files of every length below 8.
  for (size_t n = 0; n < 8; ++n) {
    std::vector<uint8_t> b(n, 0);
    try {
      WeightsFile::from_memory(b.data(), b.size(), "short.safetensors");
      ADD_FAILURE() << n;
    } catch (const WeightsError& e) {
      EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos);
    }
  }
  // The valid neighbours of the table must load: zero-sized tensors sharing an offset, a
  // scalar, spaces after the JSON, tensors listed out of offset order.
  FileParts ok = base_parts();
  ok.entries.push_back({"empty.a", entry_json("F32", "[0,5]", 30, 30)});
  ok.entries.push_back({"empty.b", entry_json("BF16", "[3,0,2147483647]", 30, 30)});
  ok.entries.push_back({"empty.first", entry_json("F16", "[0]", 0, 0)});
  // Config nested exactly 32 deep (an ignored key): allowed.
  ok.metadata = metadata_json("mmism", "1", R"({"tasks":["depth"],"x":)" + std::string(31, '[') + std::string(31, ']') + "}");
  ok.raw_header = ok.header_text() + "      ";
  WeightsFile w = load(ok, "ok.safetensors");
  EXPECT_EQ(w.tensor_count(), 6u);
  EXPECT_TRUE(w.floats("empty.b").empty());
  EXPECT_EQ(w.tensor("empty.b").shape(), (Shape{3, 0, 2147483647}));
  read_everything(w);
  write_case(kCaseDir, "valid_neighbours", ok.bytes());
  manifest.push_back({{"file", "valid_neighbours.safetensors"}, {"valid", true}});
  write_case(kCaseDir, "valid_base", base_parts().bytes());
  manifest.push_back({{"file", "valid_base.safetensors"}, {"valid", true}});
  std::ofstream(kCaseDir + "/hostile.json") << manifest.dump(1);
}

TEST(WeightsReader, EveryTruncationIsRejected) {
  FileParts p = base_parts();
  std::vector<uint8_t> b = p.bytes();
  for (size_t n = 0; n < b.size(); ++n) {
    SCOPED_TRACE(n);
    try {
      WeightsFile::from_memory(b.data(), n, "cut.safetensors");
      ADD_FAILURE() << "prefix of " << n << " bytes accepted";
    } catch (const WeightsError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("cut.safetensors: ", 0), 0u);
    }
  }
  // The header length field still says the whole header: a data-only truncation names a tensor.
  try {
    WeightsFile::from_memory(b.data(), b.size() - 3, "cut.safetensors");
    ADD_FAILURE();
  } catch (const WeightsError& e) {
    EXPECT_NE(std::string(e.what()).find("'conv.weight'"), std::string::npos) << e.what();
  }
}

// Seeded random bit flips of the base file: each variant is rejected with a WeightsError naming
// the file, or (a flip in a data byte, a name, a space) loads and reads without trouble.
// The verdicts are recorded for the Python reader's cross-check.
TEST(WeightsReader, RandomBitFlipsAreRejectedOrLoadCleanly) {
  std::filesystem::create_directories(kCaseDir + "/flips");
  std::vector<uint8_t> base = base_parts().bytes();
  std::mt19937 rng(20240611);
  int accepted = 0, rejected = 0;
  nlohmann::json verdicts = nlohmann::json::array();
  for (int it = 0; it < 4000; ++it) {
    std::vector<uint8_t> b = base;
    int flips = 1 + int(rng() % 3);
    for (int k = 0; k < flips; ++k) b[rng() % b.size()] ^= uint8_t(1u << (rng() % 8));
    bool ok = false;
    try {
      WeightsFile w = WeightsFile::from_memory(b.data(), b.size(), "flip.safetensors");
      read_everything(w);
      try {
        parse_config(w.config_json(), w.source());
      } catch (const WeightsError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("flip.safetensors: ", 0), 0u) << e.what();
      }
      ok = true;
      ++accepted;
    } catch (const WeightsError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("flip.safetensors: ", 0), 0u) << e.what();
      ++rejected;
    }
    if (it < 400) {  // a sample for the Python cross-check
      std::string name = "flip_" + std::to_string(it);
      write_case(kCaseDir + "/flips", name, b);
      verdicts.push_back({{"file", "flips/" + name + ".safetensors"}, {"valid", ok}});
    }
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(rejected, 1000);
  std::ofstream(kCaseDir + "/flips.json") << verdicts.dump(1);
}

}  // namespace
}  // namespace mmism
