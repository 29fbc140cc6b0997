// JSON parsing that rejects what nlohmann accepts silently: duplicate object keys (it keeps the
// last one, so two tensors of one name would hide each other), raw NUL bytes (it stops there),
// and nesting deeper than kMaxJsonNesting.
#pragma once
#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

namespace mmism {

constexpr int kMaxJsonNesting = 32;  // objects and arrays open at once

// Throws WeightsError "<source>: <what>: ..." on malformed JSON or a duplicate key.
nlohmann::json parse_json_strict(const char* text, size_t size, const std::string& source,
                                 const std::string& what);

}  // namespace mmism
