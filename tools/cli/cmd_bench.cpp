// `mmism bench`: whole-frame and per-stage latency on a synthetic room-like frame, at 1 thread
// and at N threads in one process (one Model, one State per thread count), with GFLOP/s from
// the stages' FLOP counts and the process's peak resident memory (getrusage).
//
// --random: the core has no Python, so random weights come from the exporter:
// `tools/export --random --seed 0` (found beside the executable's source tree or via
// $MMISM_EXPORT) writes a temporary file that is loaded and deleted. Without Python + torch,
// give --weights FILE (e.g. the demo's demo/weights/mmism_random.safetensors).
//
// --contend busy|twin: each thread count is timed again with a competing process running
// (cmd_bench_contend.h), median and p90 printed next to the uncontended ones.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <numeric>
#include <thread>

#include <nlohmann/json.hpp>

#include <mmism/mmism.h>
#include "src/io/write.h"
#include "src/kernels/isa.h"
#include "src/runtime/stage_timer.h"
#include "tools/cli/cmd_bench_contend.h"
#include "tools/cli/commands.h"

namespace mmism::cli {

namespace {

using json = nlohmann::json;

struct SynthFrame {
  std::vector<uint8_t> rgb;
  std::vector<float> depth;
  Frame frame;
};

// A floor/wall ramp with a box and texture: enough structure for every stage to do real work.
SynthFrame make_frame(int W, int H) {
  SynthFrame s;
  s.rgb.resize(size_t(W) * H * 3);
  s.depth.resize(size_t(W) * H);
  uint32_t rng = 12345;
  auto next = [&] { rng = rng * 1664525u + 1013904223u; return (rng >> 8) / 16777216.f; };
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      size_t i = size_t(v) * W + u;
      float d = 1.f + 5.f * (1.f - float(v) / H) * (1.f - float(v) / H) + 0.3f * std::sin(u / 40.f);
      bool box = v >= 60 && v < 140 && u >= 90 && u < 170;
      if (box) d = 1.4f;
      s.depth[i] = next() < 0.1f ? 0.f : d;
      float r = 128 + 80 * std::sin(u / 23.f), g = 128 + 80 * std::cos(v / 17.f), b = 128 + 60 * std::sin((u + v) / 31.f);
      if (box) r = 200, g = 60, b = 40;
      s.rgb[i * 3 + 0] = uint8_t(std::clamp(r + 24 * (next() - 0.5f), 0.f, 255.f));
      s.rgb[i * 3 + 1] = uint8_t(std::clamp(g + 24 * (next() - 0.5f), 0.f, 255.f));
      s.rgb[i * 3 + 2] = uint8_t(std::clamp(b + 24 * (next() - 0.5f), 0.f, 255.f));
    }
  Frame& f = s.frame;
  f.rgb = s.rgb.data();
  f.width = W;
  f.height = H;
  f.depth = s.depth.data();
  f.fx = f.fy = 211.5f * W / 256.f;
  f.cx = (W - 1) / 2.f;
  f.cy = (H - 1) / 2.f;
  f.has_pose = true;
  // Camera 1.4 m above the floor, looking horizontally along world +y.
  f.pose = {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1.4, 0, 0, 0, 1};
  return s;
}

double peak_rss_mb() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // kilobytes on Linux
}

std::string find_exporter() {
  if (const char* e = std::getenv("MMISM_EXPORT")) return e;
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) {
    std::string dir(buf, size_t(n));
    for (int up = 0; up < 3; ++up) {
      dir = dir.substr(0, dir.rfind('/'));
      std::string cand = dir + "/tools/export";
      if (::access(cand.c_str(), X_OK) == 0) return cand;
    }
  }
  return "";
}

struct RunStats {
  int threads = 0;
  int frames_fewer = 0;  // frames the governor ran on fewer threads (not in `stage`)
  std::vector<double> frame_ms;
  std::vector<int> frame_threads;  // the team each timed frame ran on
  std::vector<std::string> order;
  std::map<std::string, std::pair<double, double>> stage;  // sum ms, gflop per frame
  std::map<std::string, int> lane;  // StageTime::lane: 1 and 2 ran side by side
};

// `iters` frames after `warmup` on a State of its own at `threads` (adaptive: the library's
// default team governor). Frame times are of every frame; stage times only of the frames that
// ran on `threads`.
RunStats time_frames(const Model& model, const Frame& frame, Tasks tasks, int threads, bool adaptive,
                     int warmup, int iters) {
  auto state = model.new_state();
  state->set_threads(threads);
  state->set_adaptive_threads(adaptive);
  RunStats st;
  st.threads = threads;
  for (int it = 0; it < warmup + iters; ++it) {
    Result r = model.run(frame, tasks, *state);
    if (it < warmup) continue;
    st.frame_ms.push_back(r.timings.back().ms);  // "total"
    st.frame_threads.push_back(r.threads);
    if (r.threads != threads) {
      ++st.frames_fewer;
      continue;
    }
    for (const auto& t : r.timings) {
      if (t.name == "total") continue;
      if (!st.stage.count(t.name)) st.order.push_back(t.name);
      st.stage[t.name].first += t.ms;
      st.stage[t.name].second += t.gflop;
      st.lane[t.name] = t.lane;
    }
  }
  return st;
}

// "neck, head_seg | head_depth, det.sampling": the stages of lanes 1 and 2 (without the
// " cpu" parts), empty when none ran side by side.
std::string side_by_side(const RunStats& st) {
  std::string lanes[2];
  for (const auto& n : st.order) {
    const int l = st.lane.at(n);
    if (l < 1 || l > 2 || is_overlapped_part(n)) continue;
    lanes[l - 1] += (lanes[l - 1].empty() ? "" : ", ") + n;
  }
  return lanes[0].empty() && lanes[1].empty() ? "" : lanes[0] + " | " + lanes[1];
}

struct FrameTimes {
  double mean = 0, median = 0, best = 0, p90 = 0;
};

FrameTimes frame_times(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  return {std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size(), ms[ms.size() / 2], ms.front(),
          ms[std::min(ms.size() - 1, ms.size() * 9 / 10)]};
}

// The temporary --random weights, removed when the bench ends (a --contend twin loads them too).
struct TempFile {
  std::string path;
  ~TempFile() {
    if (!path.empty()) std::remove(path.c_str());
  }
};

// `bench --competitor` (the twin of --contend twin): "ready" after the first frame, then
// frames until the bench that started it kills it.
[[noreturn]] void compete(const Model& model, const Frame& frame, Tasks tasks, int threads, bool adaptive,
                          std::ostream& out) {
  auto state = model.new_state();
  state->set_threads(threads);
  state->set_adaptive_threads(adaptive);
  model.run(frame, tasks, *state);
  out << "ready" << std::endl;
  for (;;) model.run(frame, tasks, *state);
}

}  // namespace

int cmd_bench(const BenchOptions& o, std::ostream& out, std::ostream& err) {
  std::string path = o.weights;
  TempFile tmp;
  if (o.random) {
    std::string exporter = find_exporter();
    if (exporter.empty()) {
      err << "mmism bench --random: tools/export not found (set MMISM_EXPORT or give --weights FILE)\n";
      return kUsage;
    }
    tmp.path = "/tmp/mmism_bench_random_" + std::to_string(::getpid()) + ".safetensors";
    std::string cmd = "'" + exporter + "' --random --seed 0 --out '" + tmp.path + "' > /dev/null";
    err << "mmism bench: writing random weights with " << exporter << "\n";
    if (std::system(cmd.c_str()) != 0) {
      err << "mmism bench --random: " << exporter << " failed (it needs a Python with torch: tools/setup python); "
          << "give --weights FILE instead\n";
      return kUsage;
    }
    path = tmp.path;
  }
  std::shared_ptr<const Model> model;
  try {
    model = Model::load(path, {});
  } catch (const std::exception& e) {
    err << "mmism bench: " << e.what() << "\n";
    return kUsage;
  }
  Tasks tasks = model->available_tasks();
  try {
    if (!o.tasks.empty()) tasks = Tasks::parse(o.tasks);
  } catch (const std::exception& e) {
    err << "mmism bench: " << e.what() << "\n";
    return kUsage;
  }
  const int hw = std::max(1, int(std::thread::hardware_concurrency()));
  const int N = o.threads > 0 ? o.threads : hw;
  std::vector<int> counts = {1};
  if (N != 1) counts.push_back(N);

  SynthFrame sf = make_frame(model->input_width(), model->input_height());
  const bool adaptive = !o.fixed_threads;
  if (o.competitor) compete(*model, sf.frame, tasks, N, adaptive, out);
  const double rss_loaded = peak_rss_mb();
  std::vector<RunStats> all, contended;
  try {
    for (int threads : counts)
      all.push_back(time_frames(*model, sf.frame, tasks, threads, adaptive, o.warmup, o.iters));
    // Contended after all uncontended runs, each with a fresh competitor (busy: the same spinner;
    // twin: a second bench at the same thread count as this run).
    for (int threads : counts) {
      if (o.contend.empty()) break;
      Competitor rival(o.contend, path, o.tasks, o.contend == "twin" ? threads : 1, o.fixed_threads);
      contended.push_back(time_frames(*model, sf.frame, tasks, threads, adaptive, o.warmup, o.iters));
    }
  } catch (const std::exception& e) {
    err << "mmism bench: " << e.what() << "\n";
    return kSomeFailed;
  }

  json runs = json::array();
  char line[256];
  out << "mmism bench: " << model->source() << " (" << model->checksum() << "), tasks " << tasks.str()
      << ", " << o.iters << " frames after " << o.warmup << " warm-up, "
      << (adaptive ? "adaptive team (--fixed-threads: off)" : "fixed team") << "\n";
  out << "kernels at " << kern::isa_summary() << "\n";
  for (size_t i = 0; i < all.size(); ++i) {
    const RunStats& st = all[i];
    const FrameTimes ft = frame_times(st.frame_ms);
    const int staged = std::max(1, o.iters - st.frames_fewer);  // frames behind the stage table
    double gflop = 0;
    for (const auto& [n, v] : st.stage)
      if (!is_overlapped_part(n)) gflop += v.second / staged;
    std::snprintf(line, sizeof line,
                  "\n%d thread(s): frame mean %.2f ms, median %.2f, min %.2f, p90 %.2f; %.2f GFLOP, %.1f GFLOP/s\n",
                  st.threads, ft.mean, ft.median, ft.best, ft.p90, gflop, ft.mean > 0 ? gflop / ft.mean * 1e3 : 0);
    out << line;
    if (st.frames_fewer > 0) {
      std::snprintf(line, sizeof line, "  %d of %d frames ran on 1 thread (the team governor's probes or its choice)\n",
                    st.frames_fewer, o.iters);
      out << line;
    }
    out << "  stage                          ms      GFLOP   GFLOP/s\n";
    json stages = json::array();
    for (const auto& n : st.order) {
      double sms = st.stage.at(n).first / staged, sg = st.stage.at(n).second / staged;
      std::snprintf(line, sizeof line, "  %-28s %7.3f  %8.3f  %8.1f\n", n.c_str(), sms, sg, sms > 0 ? sg / sms * 1e3 : 0);
      out << line;
      stages.push_back({{"name", n}, {"ms", sms}, {"gflop", sg}, {"gflops", sms > 0 ? sg / sms * 1e3 : 0},
                        {"lane", st.lane.at(n)}});
    }
    const std::string beside = side_by_side(st);
    if (!beside.empty())
      out << "  side by side, one thread each (their ms overlap; the frame median is wall time): " << beside << "\n";
    json run = {{"threads", st.threads}, {"frame_ms_mean", ft.mean}, {"frame_ms_median", ft.median},
                {"frame_ms_min", ft.best}, {"frame_ms_p90", ft.p90}, {"gflop", gflop},
                {"gflops", ft.mean > 0 ? gflop / ft.mean * 1e3 : 0}, {"stages", stages},
                {"frames_on_fewer_threads", st.frames_fewer}, {"frame_ms", st.frame_ms},
                {"frame_threads", st.frame_threads}};
    if (i < contended.size()) {
      const FrameTimes ct = frame_times(contended[i].frame_ms);
      std::snprintf(line, sizeof line,
                    "  contended (%s): frame median %.2f ms, p90 %.2f (uncontended %.2f, %.2f): %.2fx, %.2fx; "
                    "%d of %d frames on 1 thread\n",
                    o.contend.c_str(), ct.median, ct.p90, ft.median, ft.p90, ct.median / ft.median, ct.p90 / ft.p90,
                    contended[i].frames_fewer, o.iters);
      out << line;
      run["contended"] = {{"competitor", o.contend}, {"frame_ms_mean", ct.mean}, {"frame_ms_median", ct.median},
                          {"frame_ms_min", ct.best}, {"frame_ms_p90", ct.p90},
                          {"frames_on_fewer_threads", contended[i].frames_fewer},
                          {"frame_ms", contended[i].frame_ms}, {"frame_threads", contended[i].frame_threads}};
    }
    runs.push_back(run);
  }
  const double rss = peak_rss_mb();
  std::snprintf(line, sizeof line, "\npeak RSS %.1f MB (%.1f MB after loading)\n", rss, rss_loaded);
  out << line;
  if (!o.json.empty()) {
    json j = {{"weights", model->source()}, {"checksum", model->checksum()}, {"tasks", tasks.str()},
              {"iters", o.iters},           {"warmup", o.warmup},             {"runs", runs},
              {"peak_rss_mb", rss},         {"rss_after_load_mb", rss_loaded}};
    try {
      io::write_file_atomic(o.json, j.dump(1) + "\n");
    } catch (const std::exception& e) {
      err << "mmism bench: " << e.what() << "\n";
      return kSomeFailed;
    }
  }
  return kOk;
}

}  // namespace mmism::cli
