// libFuzzer target: arbitrary bytes as a .traj file. Trajectory::parse keeps the good lines
// and remembers the bad ones; lookup() returns a pose or throws FrameError, at any time.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "src/io/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const mmism::io::Trajectory t = mmism::io::Trajectory::parse(text, "fuzz.traj");
  for (double time : {0.0, 1000.0, 1000.1, 1000.1049, -5.0, 1e6}) {
    try {
      const mmism::io::Pose p = t.lookup(time);
      if (p.valid)
        for (double v : p.cam_to_world)
          if (!std::isfinite(v)) __builtin_trap();
    } catch (const mmism::io::FrameError&) {
    }
  }
  return 0;
}
