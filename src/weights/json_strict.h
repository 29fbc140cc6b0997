// JSON parsing that rejects what nlohmann accepts silently: duplicate object keys (it keeps the
// last one, so two tensors of one name would hide each other).
#pragma once
#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

namespace mmism {

// Throws WeightsError "<source>: <what>: ..." on malformed JSON or a duplicate key.
nlohmann::json parse_json_strict(const char* text, size_t size, const std::string& source,
                                 const std::string& what);

}  // namespace mmism
