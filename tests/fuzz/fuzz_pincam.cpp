// libFuzzer target: arbitrary bytes as a .pincam file. parse_pincam_text returns intrinsics
// within the documented bounds (finite, positive integer size, positive focal lengths) or
// throws FrameError.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "src/io/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mmism::io::Intrinsics k = mmism::io::parse_pincam_text(text, "fuzz.pincam");
    if (k.width < 1 || k.height < 1 || !(k.fx > 0) || !(k.fy > 0) || !(k.fx <= 1e6) || !(k.fy <= 1e6) ||
        !(std::fabs(k.cx) <= 1e6) || !(std::fabs(k.cy) <= 1e6))
      __builtin_trap();
  } catch (const mmism::io::FrameError&) {
  }
  return 0;
}
