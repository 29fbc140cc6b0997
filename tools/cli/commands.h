// The mmism CLI subcommands, one file each (cmd_<name>.cpp); main.cpp parses with CLI11.
#pragma once
#include <ostream>
#include <string>

#include "src/io/synth.h"

namespace mmism::cli {

// Exit codes (docs/interfaces.md): 0 all done, 1 some frames failed, 2 usage / unusable input.
constexpr int kOk = 0, kSomeFailed = 1, kUsage = 2;

// `mmism info FILE`: config, tasks, tensor count, dtypes, size, checksum. (cmd_info.cpp)
int cmd_info(const std::string& path, std::ostream& out, std::ostream& err);

}  // namespace mmism::cli

namespace mmism::cli {
// `mmism eval --pred DIR --gt SCENE_OR_ROOT [--json FILE] [--baseline lidar-bilinear|lidar-nearest]`
// (cmd_eval.cpp); `baseline` empty for none.
int cmd_eval(const std::string& pred, const std::string& gt, const std::string& json_path,
             const std::string& baseline, std::ostream& out, std::ostream& err);
// `mmism synth --out DIR [--scenes N] [--frames N] [--seed S] [--min-people N] [--max-people N]
// [--mesh]` (cmd_synth.cpp)
int cmd_synth(const std::string& out_dir, const io::SynthOptions& opt, std::ostream& out,
              std::ostream& err);
}  // namespace mmism::cli

#include <vector>

namespace mmism::cli {
// `mmism run` (cmd_run.cpp). Options as docs/interfaces.md; shard_index in [0, shard_count).
struct RunOptions {
  std::string weights, out, tasks;  // tasks "" = every task the weights file holds
  std::vector<std::string> inputs;  // scene folders or roots
  int threads = 0, every = 1, shard_index = 0, shard_count = 1;
  bool resume = false, no_vis = false, save_points = false;
  bool progress = true;  // the progress line on stderr
  bool serial = false;   // read, run and write one frame after the other (no pipeline)
  int frames_in_flight = 0;  // frames run at once, each on its share of the threads (0 = auto)
  bool fixed_threads = false;  // Options::adapt_threads = false
  float vis_min_score = 0.3f;           // panels draw boxes / people scoring at least this,
  int vis_max_boxes = 15, vis_max_people = 10;  // at most this many of the best
  bool overwrite = false;           // replace outputs made with other weights
  bool allow_missing_pose = false;  // run pose-less frames of posed scenes in camera coordinates
  long long max_image_pixels = 0;   // 0 = io::kDefaultMaxImagePixels
  long long memory_limit_mb = 4096; // Options::memory_limit_mb (0 = no limit)
};
int cmd_run(const RunOptions& opts, std::ostream& out, std::ostream& err);

// `mmism dump` (cmd_dump.cpp): one frame from a scene (scene + ts) or from files (rgb, depth,
// pincam), optional points .npy, the named tensors written as <out>/<name>.npy.
struct DumpOptions {
  std::string weights, scene, ts, rgb, depth, pincam, points, out, tasks;
  std::vector<std::string> tensors;
  bool list = false;  // print every tensor name with its shape instead of writing files
  int threads = 0;
};
int cmd_dump(const DumpOptions& opts, std::ostream& out, std::ostream& err);

// `mmism bench` (cmd_bench.cpp): latency of whole frames and stages at 1 and N threads.
struct BenchOptions {
  std::string weights, json, tasks;
  std::string contend;      // "" none, "busy" or "twin": also timed against that competitor
  bool competitor = false;  // the twin of --contend twin: frames until killed
  bool fixed_threads = false;  // every frame on the full team (no Options::adapt_threads)
  bool random = false;
  int threads = 0, iters = 20, warmup = 2;
};
int cmd_bench(const BenchOptions& opts, std::ostream& out, std::ostream& err);

// `mmism verify FILE` (cmd_verify.cpp): 0 pass, 1 fail, 2 no self-test / unusable file.
int cmd_verify(const std::string& path, int threads, std::ostream& out, std::ostream& err);
}  // namespace mmism::cli
