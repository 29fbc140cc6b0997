// libFuzzer target: arbitrary bytes as the config JSON of a weights file. parse_config must
// return a Config or throw WeightsError; a parsed Config must print and parse back.
#include <cstddef>
#include <cstdint>
#include <string>

#include "src/weights/config.h"
#include "src/weights/weights_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    mmism::Config c = mmism::parse_config(text, "fuzz.json");
    const std::string printed = mmism::config_to_json(c);
    mmism::Config back = mmism::parse_config(printed, "printed");
    if (mmism::config_to_json(back) != printed) __builtin_trap();
  } catch (const mmism::WeightsError&) {
  }
  return 0;
}
