// `mmism bench`: whole-frame and per-stage latency on a synthetic room-like frame, at 1 thread
// and at N threads in one process (one Model, one State per thread count), with GFLOP/s from
// the stages' FLOP counts and the process's peak resident memory (getrusage).
//
// --random: the core has no Python, so random weights come from the exporter:
// `tools/export --random --seed 0` (found beside the executable's source tree or via
// $MMISM_EXPORT) writes a temporary file that is loaded and deleted. Without Python + torch,
// give --weights FILE (e.g. the demo's demo/weights/mmism_random.safetensors).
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
#include "tools/cli/commands.h"

namespace mmism::cli {

namespace {

bool is_overlapped_part(const std::string& stage) {
  const std::string suffix = " cpu";
  return stage.size() > suffix.size() && stage.compare(stage.size() - suffix.size(), suffix.size(), suffix) == 0;
}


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
  std::vector<double> frame_ms;
  std::vector<std::string> order;
  std::map<std::string, std::pair<double, double>> stage;  // sum ms, gflop per frame
};

}  // namespace

int cmd_bench(const BenchOptions& o, std::ostream& out, std::ostream& err) {
  std::string path = o.weights, tmp;
  if (o.random) {
    std::string exporter = find_exporter();
    if (exporter.empty()) {
      err << "mmism bench --random: tools/export not found (set MMISM_EXPORT or give --weights FILE)\n";
      return kUsage;
    }
    tmp = "/tmp/mmism_bench_random_" + std::to_string(::getpid()) + ".safetensors";
    std::string cmd = "'" + exporter + "' --random --seed 0 --out '" + tmp + "' > /dev/null";
    err << "mmism bench: writing random weights with " << exporter << "\n";
    if (std::system(cmd.c_str()) != 0) {
      std::remove(tmp.c_str());
      err << "mmism bench --random: " << exporter << " failed (it needs a Python with torch: tools/setup python); "
          << "give --weights FILE instead\n";
      return kUsage;
    }
    path = tmp;
  }
  std::shared_ptr<const Model> model;
  try {
    model = Model::load(path, {});
  } catch (const std::exception& e) {
    if (!tmp.empty()) std::remove(tmp.c_str());
    err << "mmism bench: " << e.what() << "\n";
    return kUsage;
  }
  if (!tmp.empty()) std::remove(tmp.c_str());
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
  const double rss_loaded = peak_rss_mb();
  std::vector<RunStats> all;
  try {
    for (int threads : counts) {
      auto state = model->new_state();
      state->set_threads(threads);
      RunStats st;
      st.threads = threads;
      for (int it = 0; it < o.warmup + o.iters; ++it) {
        Result r = model->run(sf.frame, tasks, *state);
        if (it < o.warmup) continue;
        for (const auto& t : r.timings) {
          if (t.name == "total") {
            st.frame_ms.push_back(t.ms);
            continue;
          }
          if (!st.stage.count(t.name)) st.order.push_back(t.name);
          st.stage[t.name].first += t.ms;
          st.stage[t.name].second += t.gflop;
        }
      }
      all.push_back(std::move(st));
    }
  } catch (const std::exception& e) {
    err << "mmism bench: " << e.what() << "\n";
    return kSomeFailed;
  }

  json runs = json::array();
  char line[256];
  out << "mmism bench: " << model->source() << " (" << model->checksum() << "), tasks " << tasks.str()
      << ", " << o.iters << " frames after " << o.warmup << " warm-up\n";
  for (const auto& st : all) {
    std::vector<double> ms = st.frame_ms;
    std::sort(ms.begin(), ms.end());
    const double mean = std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size();
    const double median = ms[ms.size() / 2], best = ms.front(), p90 = ms[std::min(ms.size() - 1, ms.size() * 9 / 10)];
    double gflop = 0;
    // Entries ending in " cpu" are thread time of parts overlapped inside a stage
    // (detector3d.h); their FLOPs are already in the stage's own entry.
    for (const auto& [n, v] : st.stage)
      if (!is_overlapped_part(n)) gflop += v.second / o.iters;
    std::snprintf(line, sizeof line,
                  "\n%d thread(s): frame mean %.2f ms, median %.2f, min %.2f, p90 %.2f; %.2f GFLOP, %.1f GFLOP/s\n",
                  st.threads, mean, median, best, p90, gflop, mean > 0 ? gflop / mean * 1e3 : 0);
    out << line;
    out << "  stage                          ms      GFLOP   GFLOP/s\n";
    json stages = json::array();
    for (const auto& n : st.order) {
      double sms = st.stage.at(n).first / o.iters, sg = st.stage.at(n).second / o.iters;
      std::snprintf(line, sizeof line, "  %-28s %7.3f  %8.3f  %8.1f\n", n.c_str(), sms, sg, sms > 0 ? sg / sms * 1e3 : 0);
      out << line;
      stages.push_back({{"name", n}, {"ms", sms}, {"gflop", sg}, {"gflops", sms > 0 ? sg / sms * 1e3 : 0}});
    }
    runs.push_back({{"threads", st.threads}, {"frame_ms_mean", mean}, {"frame_ms_median", median},
                    {"frame_ms_min", best}, {"frame_ms_p90", p90}, {"gflop", gflop},
                    {"gflops", mean > 0 ? gflop / mean * 1e3 : 0}, {"stages", stages}});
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
