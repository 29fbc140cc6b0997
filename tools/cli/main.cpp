// `mmism` command line: parses with CLI11 and hands each subcommand to its cmd_<name>.cpp.
// Exit codes (docs/interfaces.md): 0 all done, 1 some frames failed / check failed, 2 usage error or
// unusable weights / input.
#include <exception>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.h"

namespace {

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
  app.require_subcommand(1);
  app.set_version_flag("--version", "mmism 0.1.0");

  RunOptions run;
  std::string shard = "0/1";
  auto* c_run = app.add_subcommand("run", "run the model over scenes and write per-scene outputs");
  c_run->add_option("--weights", run.weights, "weights file (.safetensors)")->required();
  c_run->add_option("--out", run.out, "output folder (one sub-folder per scene)")->required();
  c_run->add_option("--tasks", run.tasks, "comma list of depth,seg,pose,det,ego or all (default: every task in the file)");
  c_run->add_option("--threads", run.threads, "threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  c_run->add_option("--every", run.every, "use every K-th frame of each scene")->check(CLI::PositiveNumber);
  c_run->add_flag("--resume", run.resume, "skip frames whose outputs already exist");
  c_run->add_option("--shard", shard, "I/N: process only scene k with k mod N == I (0-based, scenes sorted by video id)");
  c_run->add_flag("--no-vis", run.no_vis, "do not write the vis/ panels");
  c_run->add_flag("--save-points", run.save_points, "write points/<id>_<ts>.ply (predicted depth, world frame)");
  c_run->add_flag("!--no-progress", run.progress, "no progress line on stderr");
  c_run->add_flag("--overwrite", run.overwrite, "replace the outputs of a run with other weights in --out");
  c_run->add_flag("--allow-missing-pose", run.allow_missing_pose,
                  "run frames without a pose in a scene with a trajectory in camera coordinates");
  c_run->add_option("--max-image-pixels", run.max_image_pixels, "refuse input images above this many pixels")
      ->check(CLI::NonNegativeNumber);
  c_run->add_option("--memory-limit-mb", run.memory_limit_mb, "refuse weights whose run needs more (0 = no limit)")
      ->check(CLI::NonNegativeNumber);
  c_run->add_option("inputs", run.inputs, "scene folders or folders of scenes")->required();

  std::string e_pred, e_gt, e_json;
  auto* c_eval = app.add_subcommand("eval", "score `mmism run` outputs against ground truth");
  c_eval->add_option("--pred", e_pred, "output folder of mmism run")->required();
  c_eval->add_option("--gt", e_gt, "scene folder or folder of scenes")->required();
  c_eval->add_option("--json", e_json, "also write the metrics here");

  BenchOptions bench;
  auto* c_bench = app.add_subcommand("bench", "latency per frame and per stage at 1 and N threads");
  auto* o_bw = c_bench->add_option("--weights", bench.weights, "weights file");
  auto* o_br = c_bench->add_flag("--random", bench.random, "random weights from tools/export --random --seed 0");
  o_bw->excludes(o_br);
  c_bench->add_option("--threads", bench.threads, "N (0 = all cores)")->check(CLI::NonNegativeNumber);
  c_bench->add_option("--iters", bench.iters, "timed frames per thread count")->check(CLI::PositiveNumber);
  c_bench->add_option("--warmup", bench.warmup, "untimed frames first")->check(CLI::NonNegativeNumber);
  c_bench->add_option("--tasks", bench.tasks, "tasks to run (default: every task in the file)");
  c_bench->add_option("--json", bench.json, "also write the results here");

  std::string info_file;
  auto* c_info = app.add_subcommand("info", "config, tasks, tensor count, dtypes, size, checksum");
  c_info->add_option("FILE", info_file, "weights file")->required();

  std::string verify_file;
  int verify_threads = 0;
  auto* c_verify = app.add_subcommand("verify", "run the self-test vector stored in the weights file");
  c_verify->add_option("FILE", verify_file, "weights file")->required();
  c_verify->add_option("--threads", verify_threads, "threads (0 = all cores)")->check(CLI::NonNegativeNumber);

  DumpOptions dump;
  auto* c_dump = app.add_subcommand("dump", "write stage tensors of one frame as .npy");
  c_dump->add_option("--weights", dump.weights, "weights file")->required();
  c_dump->add_option("--scene", dump.scene, "scene folder");
  c_dump->add_option("--ts", dump.ts, "frame timestamp in the scene, e.g. 305.244");
  c_dump->add_option("--rgb", dump.rgb, "RGB image");
  c_dump->add_option("--depth", dump.depth, "16-bit depth PNG in millimetres");
  c_dump->add_option("--pincam", dump.pincam, ".pincam intrinsics (width height fx fy cx cy)");
  c_dump->add_option("--points", dump.points, "(N, 3+d) float .npy fed straight to the 3D branch");
  c_dump->add_option("--tensor", dump.tensors, "tensor names (docs/interfaces.md; also input.rgb, input.sparse, input.K, input.pose)")
      ->required();
  c_dump->add_option("--tasks", dump.tasks, "tasks to run (default: every task in the file)");
  c_dump->add_option("--threads", dump.threads, "threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  c_dump->add_option("--out", dump.out, "output folder")->required();

  std::string s_out;
  int s_scenes = 1, s_frames = 10;
  unsigned s_seed = 0;
  auto* c_synth = app.add_subcommand("synth", "make synthetic ARKitScenes-style scenes");
  c_synth->add_option("--out", s_out, "output root")->required();
  c_synth->add_option("--scenes", s_scenes, "number of scenes")->check(CLI::PositiveNumber);
  c_synth->add_option("--frames", s_frames, "frames per scene")->check(CLI::PositiveNumber);
  c_synth->add_option("--seed", s_seed, "random seed");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);  // prints help or the error
    return code == 0 ? kOk : kUsage;
  }

  try {
    if (*c_run) {
      if (!parse_shard(shard, run.shard_index, run.shard_count)) {
        std::cerr << "mmism run: --shard wants I/N with 0 <= I < N, got '" << shard << "'\n";
        return kUsage;
      }
      return cmd_run(run, std::cout, std::cerr);
    }
    if (*c_eval) return cmd_eval(e_pred, e_gt, e_json, std::cout, std::cerr);
    if (*c_bench) {
      if (bench.weights.empty() && !bench.random) {
        std::cerr << "mmism bench: give --weights FILE or --random\n";
        return kUsage;
      }
      return cmd_bench(bench, std::cout, std::cerr);
    }
    if (*c_info) return cmd_info(info_file, std::cout, std::cerr);
    if (*c_verify) return cmd_verify(verify_file, verify_threads, std::cout, std::cerr);
    if (*c_dump) return cmd_dump(dump, std::cout, std::cerr);
    if (*c_synth) return cmd_synth(s_out, s_scenes, s_frames, s_seed, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "mmism: " << e.what() << "\n";
    return kUsage;
  }
  return kUsage;
}
