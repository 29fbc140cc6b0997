// libFuzzer target: arbitrary bytes as a 3DOD annotation JSON and as a prediction box file.
// Both parsers return boxes with finite numbers and non-negative lengths, or throw their error.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/io/scene.h"

namespace {
void check(const std::vector<mmism::io::GtBox>& boxes) {
  for (const auto& b : boxes) {
    for (double v : b.centroid)
      if (!std::isfinite(v)) __builtin_trap();
    for (double v : b.lengths)
      if (!std::isfinite(v) || v < 0) __builtin_trap();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    check(mmism::io::parse_annotation_text(text, "fuzz_3dod_annotation.json"));
  } catch (const mmism::io::SceneError&) {
  }
  try {
    std::vector<float> scores;
    const auto boxes = mmism::io::parse_boxes_text(text, "fuzz_boxes.json", &scores);
    check(boxes);
    if (scores.size() != boxes.size()) __builtin_trap();
  } catch (const mmism::io::FrameError&) {
  }
  return 0;
}
