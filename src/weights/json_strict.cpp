#include "src/weights/json_strict.h"

#include <cstring>
#include <set>
#include <vector>

#include "src/weights/weights_file.h"

namespace mmism {

nlohmann::json parse_json_strict(const char* text, size_t size, const std::string& source,
                                 const std::string& what) {
  // One key set per open object; the callback sees the keys in document order.
  std::vector<std::set<std::string>> open;
  std::string duplicate;
  bool found = false;
  // Nesting is capped: a legitimate header is 3 levels deep, and 100 MB of "[" would otherwise
  // build ~100 M JSON values (gigabytes) before failing.
  int nesting = 0;
  auto cb = [&](int /*depth*/, nlohmann::json::parse_event_t ev, nlohmann::json& v) {
    using E = nlohmann::json::parse_event_t;
    if (ev == E::object_start || ev == E::array_start) {
      if (++nesting > kMaxJsonNesting)
        throw WeightsError(source + ": " + what + " nests deeper than " + std::to_string(kMaxJsonNesting) + " levels");
    }
    if (ev == E::object_end || ev == E::array_end) --nesting;
    if (ev == E::object_start) {
      open.emplace_back();
    } else if (ev == E::object_end) {
      if (!open.empty()) open.pop_back();
    } else if (ev == E::key && !open.empty() && v.is_string()) {
      const std::string& k = v.get_ref<const std::string&>();
      if (!open.back().insert(k).second && !found) {
        found = true;
        duplicate = k;
      }
    }
    return true;
  };
  // nlohmann stops at a NUL byte and ignores what follows; JSON never holds a raw NUL.
  if (const void* nul = std::memchr(text, 0, size))
    throw WeightsError(source + ": " + what + " is not valid JSON (NUL byte at offset " +
                       std::to_string(static_cast<const char*>(nul) - text) + ")");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text, text + size, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const nlohmann::json::exception& e) {
    throw WeightsError(source + ": " + what + " is not valid JSON (" + e.what() + ")");
  }
  if (found) throw WeightsError(source + ": " + what + " has the key '" + duplicate + "' twice");
  return j;
}

}  // namespace mmism
