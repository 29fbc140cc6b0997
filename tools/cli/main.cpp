// `mmism` command line: parses with CLI11 and hands each subcommand to its cmd_<name>.cpp.
// Exit codes (docs/interfaces.md): 0 all done, 1 some frames failed / check failed, 2 usage error or
// unusable weights / input.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "tools/cli/commands.h"
#include "tools/cli/io_commands.h"
#include "tools/cli/suggest.h"

namespace {

using mmism::cli::close_matches;

// run, eval, synth and dump are in mmism-io.so (tools/cli/io_commands.h says why); null, with
// the reason on stderr, when it cannot be loaded.
const mmism::cli::IoCommands* io_commands(const char* command) {
  std::string why;
  const mmism::cli::IoCommands* io = mmism::cli::load_io_commands(why);
  if (!io)
    std::cerr << "mmism " << command << ": cannot load " << mmism::cli::kIoPluginName
              << ", the part of mmism that reads and writes images and point clouds; it belongs"
                 " beside the executable or in its install's lib/mmism folder. Tried:"
              << why << "\n";
  return io;
}
using mmism::cli::did_you_mean;

// An option with a lower bound: the bound is named in --help ("... (>= 1)") and the error reads
// like English ("--every must be >= 1, got 0"; main() drops CLI11's colon after the name).
template <class T>
CLI::Option* add_at_least(CLI::App* cmd, const std::string& name, T& value, const std::string& help, long lo) {
  const std::string bound = ">= " + std::to_string(lo);
  CLI::Validator check(
      [lo, bound](std::string& text) -> std::string {
        try {
          size_t used = 0;
          long v = std::stol(text, &used);
          if (used == text.size()) return v >= lo ? "" : "must be " + bound + ", got " + text;
        } catch (const std::exception&) {
        }
        return "must be an integer " + bound + ", got '" + text + "'";
      },
      "");
  return cmd->add_option(name, value, help + " (" + bound + ")")->check(check);
}

// "--every: must be >= 1, got 0" -> "--every must be >= 1, got 0"; other CLI11 errors unchanged.
std::string english(const std::string& what) {
  const size_t at = what.find(": must be ");
  return at == std::string::npos ? what : what.substr(0, at) + what.substr(at + 1);
}

// Every subcommand, parsed or not.
std::vector<CLI::App*> all_subcommands(CLI::App& app) {
  return app.get_subcommands([](CLI::App*) { return true; });
}

// Every long option of a subcommand as typed ("--every"), for "did you mean".
std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options())
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  return names;
}

// Words CLI11 could not place (allow_extras collects them): an unknown subcommand, option or
// extra argument, named with close matches. Returns false (and prints) if there are any.
bool no_leftovers(CLI::App& app, std::ostream& err) {
  const auto subs = app.get_subcommands();
  if (subs.empty()) {
    if (app.remaining().empty()) return true;
    const std::string word = app.remaining().front();
    std::vector<std::string> commands;
    for (const CLI::App* s : all_subcommands(app)) commands.push_back(s->get_name());
    if (word.rfind("-", 0) == 0)
      err << "mmism: unknown option '" << word << "'" << did_you_mean(close_matches(word, option_names(app)));
    else
      err << "mmism: unknown command '" << word << "'" << did_you_mean(close_matches(word, commands));
    err << "\nRun 'mmism --help' for the commands.\n";
    return false;
  }
  CLI::App& sub = *subs.front();
  if (sub.remaining().empty()) return true;
  std::string word = sub.remaining().front();
  for (const auto& w : sub.remaining())
    if (w.rfind("-", 0) == 0) {
      word = w;
      break;
    }
  const std::string cmd = "mmism " + sub.get_name();
  if (word.rfind("-", 0) == 0) {
    const std::string name = word.substr(0, word.find('='));
    err << cmd << ": unknown option '" << name << "'" << did_you_mean(close_matches(name, option_names(sub)));
  } else {
    err << cmd << ": unexpected argument '" << word << "'";
  }
  err << "\nRun '" << cmd << " --help' for its options.\n";
  return false;
}

// "I/N" with 0 <= I < N.
bool parse_shard(const std::string& text, int& index, int& count) {
  size_t slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    size_t a = 0, b = 0;
    index = std::stoi(text.substr(0, slash), &a);
    count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) return false;
  } catch (const std::exception&) {
    return false;
  }
  return count >= 1 && index >= 0 && index < count;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace mmism::cli;
  CLI::App app{"mmism: indoor scene understanding (depth, ADE20K labels, human poses, 3D boxes) "
               "from ARKit-style RGB + sparse LiDAR frames"};
  // Defaults appear in every --help; subcommands copy option_defaults when they are added.
  app.option_defaults()->always_capture_default();
  // Unknown words are collected (not thrown) so that no_leftovers() can name close matches.
  app.allow_extras();
  app.require_subcommand(0, 1);
  app.set_version_flag("--version", "mmism 0.1.0");

  RunOptions run;
  std::string shard = "0/1";
  auto* c_run = app.add_subcommand("run", "run the model over scenes and write per-scene outputs");
  c_run->add_option("--weights", run.weights, "weights file (.safetensors)")->required();
  c_run->add_option("--out", run.out, "output folder (one sub-folder per scene)")->required();
  c_run->add_option("--tasks", run.tasks, "comma list of depth,seg,pose,det,ego or all (default: every task in the file)");
  add_at_least(c_run, "--threads", run.threads, "threads, 0 = all cores", 0);
  c_run->add_flag("--fixed-threads", run.fixed_threads,
                  "run every frame on --threads threads (default: a frame runs on one thread while "
                  "that is measured to be faster, e.g. when another process holds a core)");
  add_at_least(c_run, "--every", run.every, "use every K-th frame of each scene", 1);
  c_run->add_flag("--resume", run.resume, "skip frames whose outputs already exist");
  c_run->add_option("--shard", shard, "I/N: process only scene k with k mod N == I (0-based, scenes sorted by video id)");
  c_run->add_flag("--no-vis", run.no_vis, "do not write the vis/ panels");
  c_run->add_option("--vis-min-score", run.vis_min_score, "panels: draw boxes and people scoring at least this (default 0.3)");
  c_run->add_option("--vis-max-boxes", run.vis_max_boxes, "panels: at most this many 3D boxes, the best (default 15)");
  c_run->add_option("--vis-max-people", run.vis_max_people, "panels: at most this many people, the best (default 10)");
  c_run->add_flag("--save-points", run.save_points, "write points/<id>_<ts>.ply (predicted depth, world frame)");
  bool no_progress = false;
  c_run->add_flag("--no-progress", no_progress, "no progress line on stderr");
  c_run->add_flag("--serial", run.serial,
                  "read, run and write one frame after the other (default: reading the next and writing the last frame overlap the model)");
  add_at_least(c_run, "--frames-in-flight", run.frames_in_flight,
               "frames run at once, each on its share of --threads (0 = auto: 2 at two threads, "
               "one thread each, for throughput; else 1)", 0);
  c_run->add_flag("--overwrite", run.overwrite, "replace the outputs of a run with other weights in --out");
  c_run->add_flag("--allow-missing-pose", run.allow_missing_pose,
                  "run frames without a pose in a scene with a trajectory in camera coordinates");
  add_at_least(c_run, "--max-image-pixels", run.max_image_pixels,
               "refuse input images above this many pixels (0 = the default cap, 4x1920x1440)", 0);
  add_at_least(c_run, "--memory-limit-mb", run.memory_limit_mb,
               "refuse weights whose run needs more (0 = no limit)", 0);
  c_run->add_option("inputs", run.inputs, "scene folders or folders of scenes")->required()->default_str("");

  std::string e_pred, e_gt, e_json, e_baseline;
  auto* c_eval = app.add_subcommand("eval", "score `mmism run` outputs against ground truth");
  c_eval->add_option("--pred", e_pred, "output folder of mmism run")->required();
  c_eval->add_option("--gt", e_gt, "scene folder or folder of scenes")->required();
  c_eval->add_option("--json", e_json, "also write the metrics here");
  c_eval->add_option("--baseline", e_baseline,
                     "also score a trivial depth completion on the same pixels: lidar-bilinear or "
                     "lidar-nearest (the 64x48 sparse LiDAR grid upsampled)");

  BenchOptions bench;
  auto* c_bench = app.add_subcommand("bench", "latency per frame and per stage at 1 and N threads");
  auto* o_bw = c_bench->add_option("--weights", bench.weights, "weights file");
  auto* o_br = c_bench->add_flag("--random", bench.random, "random weights from tools/export --random --seed 0");
  o_bw->excludes(o_br);
  add_at_least(c_bench, "--threads", bench.threads, "N threads, 0 = all cores", 0);
  add_at_least(c_bench, "--iters", bench.iters, "timed frames per thread count", 1);
  add_at_least(c_bench, "--warmup", bench.warmup, "untimed frames first", 0);
  c_bench->add_option("--tasks", bench.tasks, "tasks to run (default: every task in the file)");
  c_bench->add_option("--json", bench.json, "also write the results here");
  c_bench->add_option("--contend", bench.contend,
                      "also time every thread count against a competitor it starts and stops: busy "
                      "(a spinning process pinned to one core) or twin (a second mmism bench, same threads)")
      ->check(CLI::IsMember({"busy", "twin"}));
  c_bench->add_flag("--fixed-threads", bench.fixed_threads,
                    "run every frame on N threads (default: a frame runs on one thread while that "
                    "is measured to be faster, as the library does by default)");
  c_bench->add_flag("--competitor", bench.competitor, "the twin of --contend twin")->group("");

  std::string info_file;
  auto* c_info = app.add_subcommand("info", "config, tasks, tensor count, dtypes, size, checksum");
  c_info->add_option("FILE", info_file, "weights file")->required();

  std::string verify_file;
  int verify_threads = 0;
  auto* c_verify = app.add_subcommand("verify", "run the self-test vector stored in the weights file");
  c_verify->add_option("FILE", verify_file, "weights file")->required();
  add_at_least(c_verify, "--threads", verify_threads, "threads, 0 = all cores", 0);

  DumpOptions dump;
  auto* c_dump = app.add_subcommand("dump", "write stage tensors of one frame as .npy");
  c_dump->add_option("--weights", dump.weights, "weights file")->required();
  c_dump->add_option("--scene", dump.scene, "scene folder");
  c_dump->add_option("--ts", dump.ts, "frame timestamp in the scene, e.g. 305.244");
  c_dump->add_option("--rgb", dump.rgb, "RGB image");
  c_dump->add_option("--depth", dump.depth, "16-bit depth PNG in millimetres");
  c_dump->add_option("--pincam", dump.pincam, ".pincam intrinsics (width height fx fy cx cy)");
  c_dump->add_option("--points", dump.points, "(N, 3+d) float .npy fed straight to the 3D branch");
  c_dump->add_option("--tensor", dump.tensors, "tensor names (docs/interfaces.md; `--list` shows them all)")
      ->default_str("");  // an empty list has no default worth showing
  c_dump->add_flag("--list", dump.list, "print every tensor name with its shape for this frame (or a blank frame)");
  c_dump->add_option("--tasks", dump.tasks, "tasks to run (default: every task in the file)");
  add_at_least(c_dump, "--threads", dump.threads, "threads, 0 = all cores", 0);
  c_dump->add_option("--out", dump.out, "output folder (required with --tensor)");

  std::string s_out;
  mmism::io::SynthOptions s_opt;
  s_opt.scenes = 1;
  auto* c_synth = app.add_subcommand("synth", "make synthetic ARKitScenes-style scenes");
  c_synth->add_option("--out", s_out, "output root")->required();
  add_at_least(c_synth, "--scenes", s_opt.scenes, "number of scenes", 1);
  add_at_least(c_synth, "--frames", s_opt.frames, "frames per scene", 1);
  c_synth->add_option("--seed", s_opt.seed, "random seed (scene k of seed S is the same for any --scenes)");
  add_at_least(c_synth, "--min-people", s_opt.min_people, "fewest people per room (0-3)", 0);
  add_at_least(c_synth, "--max-people", s_opt.max_people, "most people per room (0-3)", 0);
  c_synth->add_flag("--mesh", s_opt.mesh, "also write <id>_3dod_mesh.ply, the room as a coloured triangle mesh");

  for (CLI::App* sub : all_subcommands(app)) sub->allow_extras();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // A mistyped name explains a missing required option ("--weight" for "--weights") better.
    if (!no_leftovers(app, std::cerr)) return kUsage;
    std::cerr << english(e.what()) << "\nRun with --help for more information.\n";
    return kUsage;
  }
  if (!no_leftovers(app, std::cerr)) return kUsage;
  if (app.get_subcommands().empty()) {
    std::cerr << app.help();
    return kUsage;
  }

  try {
    if (*c_run) {
      if (!parse_shard(shard, run.shard_index, run.shard_count)) {
        std::cerr << "mmism run: --shard wants I/N with 0 <= I < N, got '" << shard << "'\n";
        return kUsage;
      }
      run.progress = !no_progress;
      const auto* io = io_commands("run");
      return io ? io->run(run, std::cout, std::cerr) : kUsage;
    }
    if (*c_eval) {
      const auto* io = io_commands("eval");
      return io ? io->eval(e_pred, e_gt, e_json, e_baseline, std::cout, std::cerr) : kUsage;
    }
    if (*c_bench) {
      if (bench.weights.empty() && !bench.random) {
        std::cerr << "mmism bench: give --weights FILE or --random\n";
        return kUsage;
      }
      return cmd_bench(bench, std::cout, std::cerr);
    }
    if (*c_info) return cmd_info(info_file, std::cout, std::cerr);
    if (*c_verify) return cmd_verify(verify_file, verify_threads, std::cout, std::cerr);
    if (*c_dump) {
      const auto* io = io_commands("dump");
      return io ? io->dump(dump, std::cout, std::cerr) : kUsage;
    }
    if (*c_synth) {
      const auto* io = io_commands("synth");
      return io ? io->synth(s_out, s_opt, std::cout, std::cerr) : kUsage;
    }
  } catch (const std::exception& e) {
    std::cerr << "mmism: " << e.what() << "\n";
    return kUsage;
  }
  return kUsage;
}
