// Builds weights files byte by byte for the reader tests: a small valid base file and the
// pieces (header text, data) that the hostile cases break one at a time.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mmism::test {

struct FileParts {
  // Header entries in document order: name -> raw JSON text of the value.
  std::vector<std::pair<std::string, std::string>> entries;
  std::string metadata;  // raw JSON text of __metadata__ ("" = left out)
  std::string data;      // data section
  std::string raw_header;  // when non-empty, used verbatim instead of entries + metadata
  bool override_length = false;
  uint64_t header_length = 0;  // written in place of the true length when override_length

  std::string header_text() const;
  std::vector<uint8_t> bytes() const;
};

// conv.bias F16 [2] @ [0,4), bn.scale BF16 [] @ [4,6), conv.weight F32 [2,3] @ [6,30); the
// tensors are listed in the header out of offset order on purpose.
FileParts base_parts();
std::string metadata_json(const std::string& format, const std::string& version, const std::string& config_json);
std::string entry_json(const std::string& dtype, const std::string& shape, uint64_t begin, uint64_t end);

}  // namespace mmism::test
