// The mmism CLI subcommands, one file each (cmd_<name>.cpp); main.cpp parses with CLI11.
#pragma once
#include <ostream>
#include <string>

namespace mmism::cli {

// Exit codes (INTERFACES.md): 0 all done, 1 some frames failed, 2 usage / unusable input.
constexpr int kOk = 0, kSomeFailed = 1, kUsage = 2;

// `mmism info FILE`: config, tasks, tensor count, dtypes, size, checksum. (cmd_info.cpp)
int cmd_info(const std::string& path, std::ostream& out, std::ostream& err);

}  // namespace mmism::cli

namespace mmism::cli {
// `mmism eval --pred DIR --gt SCENE_OR_ROOT [--json FILE]` (cmd_eval.cpp)
int cmd_eval(const std::string& pred, const std::string& gt, const std::string& json_path,
             std::ostream& out, std::ostream& err);
// `mmism synth --out DIR [--scenes N] [--frames N] [--seed S]` (cmd_synth.cpp)
int cmd_synth(const std::string& out_dir, int scenes, int frames, unsigned seed, std::ostream& out,
              std::ostream& err);
}  // namespace mmism::cli
