#include "tests/weights/weights_builder.h"

#include <cstring>

#include <nlohmann/json.hpp>

namespace mmism::test {

std::string FileParts::header_text() const {
  if (!raw_header.empty()) return raw_header;
  std::string h = "{";
  bool first = true;
  for (const auto& [name, value] : entries) {
    h += (first ? "" : ",") + nlohmann::json(name).dump() + ":" + value;
    first = false;
  }
  if (!metadata.empty()) h += std::string(first ? "" : ",") + "\"__metadata__\":" + metadata;
  return h + "}";
}

std::vector<uint8_t> FileParts::bytes() const {
  const std::string h = header_text();
  uint64_t n = override_length ? header_length : h.size();
  std::vector<uint8_t> out(8);
  for (int i = 0; i < 8; ++i) out[i] = uint8_t(n >> (8 * i));
  out.insert(out.end(), h.begin(), h.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

std::string metadata_json(const std::string& format, const std::string& version, const std::string& config) {
  return nlohmann::json{{"format", format}, {"format_version", version}, {"config", config}}.dump();
}

std::string entry_json(const std::string& dtype, const std::string& shape, uint64_t begin, uint64_t end) {
  return "{\"dtype\":\"" + dtype + "\",\"shape\":" + shape + ",\"data_offsets\":[" + std::to_string(begin) +
         "," + std::to_string(end) + "]}";
}

FileParts base_parts() {
  FileParts p;
  p.entries = {{"conv.weight", entry_json("F32", "[2,3]", 6, 30)},
               {"conv.bias", entry_json("F16", "[2]", 0, 4)},
               {"bn.scale", entry_json("BF16", "[]", 4, 6)}};
  p.metadata = metadata_json("mmism", "1", R"({"tasks":["depth"]})");
  // conv.bias = F16 {1.0, -2.0}; bn.scale = BF16 0.5; conv.weight = F32 {0, 1, 2, 3, 4, 5}.
  const uint8_t f16[4] = {0x00, 0x3c, 0x00, 0xc0};
  const uint8_t bf16[2] = {0x00, 0x3f};
  p.data.assign(reinterpret_cast<const char*>(f16), 4);
  p.data.append(reinterpret_cast<const char*>(bf16), 2);
  for (int i = 0; i < 6; ++i) {
    float f = float(i);
    char b[4];
    std::memcpy(b, &f, 4);
    p.data.append(b, 4);
  }
  return p;
}

}  // namespace mmism::test
