// `mmism synth --out DIR [--scenes N] [--frames N] [--seed S] [--min-people N] [--max-people N]`:
// synthetic ARKitScenes-style scenes (src/io/synth.h); prints where they went.
#include <exception>
#include <filesystem>

#include "src/io/synth.h"
#include "tools/cli/commands.h"

namespace mmism::cli {

int cmd_synth(const std::string& out_dir, const io::SynthOptions& opt, std::ostream& out,
              std::ostream& err) {
  if (out_dir.empty()) {
    err << "mmism synth: --out DIR is required\n";
    return kUsage;
  }
  if (opt.scenes < 1 || opt.frames < 1) {
    err << "mmism synth: --scenes and --frames must be at least 1\n";
    return kUsage;
  }
  if (opt.min_people < 0 || opt.max_people > 3 || opt.min_people > opt.max_people) {
    err << "mmism synth: need 0 <= --min-people <= --max-people <= 3\n";
    return kUsage;
  }
  std::vector<io::SynthScene> made;
  try {
    made = io::write_synthetic_scenes(out_dir, opt);
  } catch (const std::exception& e) {
    err << "mmism synth: " << e.what() << "\n";
    return kUsage;
  }
  std::error_code ec;
  const std::string root = std::filesystem::absolute(out_dir, ec).lexically_normal().string();
  out << "synth: " << made.size() << " scene(s) x " << opt.frames << " frames (seed " << opt.seed << ") in "
      << (ec ? out_dir : root) << "\n";
  for (const auto& s : made)
    out << "  " << s.dir << "  (" << s.frames << " frames, " << s.boxes << " boxes, " << s.people << " people)\n";
  return kOk;
}

}  // namespace mmism::cli
