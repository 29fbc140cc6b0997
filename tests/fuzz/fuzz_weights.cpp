// libFuzzer target: arbitrary bytes as a weights file. Everything the library does with a file
// it has just opened (validate, list, convert every tensor, parse the config, describe it, the load-time limits) must
// end in success or a WeightsError; anything else (crash, sanitizer report, other exception,
// leak) is a bug.
#include <cstddef>
#include <cstdint>

#include "src/weights/config.h"
#include "src/weights/describe.h"
#include "src/weights/weights_file.h"
#include "src/weights/model_limits.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    mmism::WeightsFile w = mmism::WeightsFile::from_memory(data, size, "fuzz.safetensors");
    for (const std::string& n : w.names()) {
      std::vector<float> f = w.floats(n, w.entry(n).shape);
      mmism::Tensor t = w.tensor(n);
      if (int64_t(f.size()) != t.numel()) __builtin_trap();
    }
    (void)w.checksum();
    mmism::Config c = mmism::parse_config(w.config_json(), w.source());
    (void)mmism::config_to_json(c);
    (void)mmism::describe_weights(w);
    mmism::check_config_runnable(c, w.source());
    mmism::check_memory_estimate(c, w.file_size(), 4096, w.source());
    mmism::check_tensors_finite(w);
  } catch (const mmism::WeightsError&) {
  }
  return 0;
}
