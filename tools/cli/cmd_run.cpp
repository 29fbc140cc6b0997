// `mmism run`: the model over every frame of one or many scenes, outputs per scene
// (docs/interfaces.md "Outputs of mmism run"):
//   OUT/<video_id>/depth/<id>_<ts>.png   seg/<id>_<ts>.png   boxes/<id>_<ts>.json
//   vis/<id>_<ts>.jpg   points/<id>_<ts>.ply   poses.json   egomotion.traj   summary.json
//   meta/<id>_<ts>.json — the per-frame record (people, ego-motion, input pose, timings), written
//   last: it marks the frame done for --resume, and poses.json / egomotion.traj / summary.json
//   are rebuilt from these records at the end of each scene, so a killed run loses nothing.
//
// Sharding is by scene: scenes (from all inputs, sorted by video id) are numbered k = 0, 1, ...
// and shard I/N takes those with k mod N == I. Per-scene files (poses.json, egomotion.traj,
// summary.json) and the ego-motion chain need a whole scene in one process.
//
// egomotion.traj: "ts rx ry rz tx ty tz", world->camera like lowres_wide.traj. Frame-to-frame
// motion T_{t-1->t} (x_t = R x_{t-1} + t in camera coordinates) is chained: W_t = T W_{t-1}.
// The chain starts at the first frame's input pose when the scene has one (so the predicted
// and the input trajectories share a world frame), else at the identity; where the chain
// breaks (a failed frame), it restarts from that frame's input pose (else the last estimate).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tools/cli/commands.h"
#include "src/io/loaded_frame.h"
#include "src/io/scene.h"
#include "src/io/vis.h"
#include "src/io/write.h"
#include <mmism/mmism.h>
#include "tools/cli/run_output_dir.h"
#include "tools/cli/io_window.h"
#include "tools/cli/run_queue.h"

namespace mmism::cli {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// The model takes no confidence map (Frame has none), so `run` does not decode it.
constexpr bool kReadConfidence = false;

struct FrameRecord {  // the meta/<id>.json of one done frame
  std::string image_id, ts;
  bool pose_missing = false;  // --allow-missing-pose ran it in camera coordinates
  std::vector<Person> people;
  bool has_ego = false;
  std::array<double, 6> ego{};
  bool has_pose = false;
  std::array<double, 16> pose{};
  std::vector<StageTime> timings;
};

json person_json(const Person& p) {
  json kps = json::array();
  for (const auto& k : p.keypoints) kps.push_back({k.x, k.y, k.score});
  return {{"box", {p.x1, p.y1, p.x2, p.y2}}, {"score", p.score}, {"keypoints", kps}};
}

Person person_from(const json& j) {
  Person p;
  p.x1 = j.at("box")[0];
  p.y1 = j.at("box")[1];
  p.x2 = j.at("box")[2];
  p.y2 = j.at("box")[3];
  p.score = j.at("score");
  for (int i = 0; i < 17; ++i) {
    const auto& k = j.at("keypoints").at(i);
    p.keypoints[i] = {k.at(0).get<float>(), k.at(1).get<float>(), k.at(2).get<float>()};
  }
  return p;
}

std::string meta_text(const FrameRecord& r, const Tasks& tasks, const std::string& checksum) {
  json people = json::array();
  for (const auto& p : r.people) people.push_back(person_json(p));
  json timings = json::array();
  for (const auto& t : r.timings) timings.push_back({{"name", t.name}, {"ms", t.ms}, {"gflop", t.gflop}});
  json j = {{"image_id", r.image_id}, {"ts", r.ts},         {"tasks", tasks.str()},
            {"people", people},       {"timings", timings}, {"weights_checksum", checksum}};
  j["ego"] = r.has_ego ? json(r.ego) : json(nullptr);
  j["input_pose"] = r.has_pose ? json(r.pose) : json(nullptr);
  if (r.pose_missing) j["pose_missing"] = true;
  return j.dump() + "\n";
}

// Reads meta/<id>.json; false when absent, unreadable, made for fewer tasks or by other weights.
bool read_meta(const std::string& path, const Tasks& want, const std::string& checksum, FrameRecord& r) {
  std::ifstream in(path);
  if (!in) return false;
  try {
    json j = json::parse(in);
    if (j.value("weights_checksum", std::string()) != checksum) return false;
    Tasks had = Tasks::parse(j.at("tasks").get<std::string>());
    if (want.without(had).any()) return false;
    r.image_id = j.at("image_id");
    r.ts = j.at("ts");
    r.pose_missing = j.value("pose_missing", false);
    r.people.clear();
    for (const auto& p : j.at("people")) r.people.push_back(person_from(p));
    r.has_ego = !j.at("ego").is_null();
    if (r.has_ego) r.ego = j.at("ego").get<std::array<double, 6>>();
    r.has_pose = !j.at("input_pose").is_null();
    if (r.has_pose) r.pose = j.at("input_pose").get<std::array<double, 16>>();
    r.timings.clear();
    for (const auto& t : j.at("timings"))
      r.timings.push_back({t.at("name").get<std::string>(), t.at("ms").get<double>(), t.at("gflop").get<double>()});
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

struct Paths {
  std::string dir;
  std::string depth(const std::string& id) const { return dir + "/depth/" + id + ".png"; }
  std::string seg(const std::string& id) const { return dir + "/seg/" + id + ".png"; }
  std::string boxes(const std::string& id) const { return dir + "/boxes/" + id + ".json"; }
  std::string vis(const std::string& id) const { return dir + "/vis/" + id + ".jpg"; }
  std::string points(const std::string& id) const { return dir + "/points/" + id + ".ply"; }
  std::string meta(const std::string& id) const { return dir + "/meta/" + id + ".json"; }
};

class Progress {
 public:
  Progress(std::ostream& err, bool on, int total) : err_(err), on_(on), total_(total) {
    tty_ = on && ::isatty(2);
  }
  void update(int done, int failed, int skipped, int computed, const std::string& scene, bool final = false) {
    if (!on_) return;
    auto now = Clock::now();
    if (!final && std::chrono::duration<double>(now - last_).count() < (tty_ ? 0.25 : 10.0)) return;
    last_ = now;
    double el = std::chrono::duration<double>(now - start_).count();
    double fps = el > 0 ? computed / el : 0;
    int left = total_ - done - failed - skipped;
    std::ostringstream s;
    s << "mmism run: " << (done + failed + skipped) << "/" << total_ << " frames (" << done << " done";
    if (failed) s << ", " << failed << " failed";
    if (skipped) s << ", " << skipped << " resumed";
    s << "), " << std::fixed << std::setprecision(1) << fps << " fps, ETA ";
    if (fps > 0) s << format_time(left / fps); else s << "?";
    s << "  [" << scene << "]";
    if (tty_) err_ << "\r" << s.str() << "\033[K" << (final ? "\n" : "") << std::flush;
    else err_ << s.str() << "\n" << std::flush;
  }

 private:
  static std::string format_time(double s) {
    char buf[32];
    int t = int(std::lround(s));
    if (t >= 3600) std::snprintf(buf, sizeof buf, "%dh%02dm", t / 3600, t / 60 % 60);
    else if (t >= 60) std::snprintf(buf, sizeof buf, "%dm%02ds", t / 60, t % 60);
    else std::snprintf(buf, sizeof buf, "%ds", t);
    return buf;
  }
  std::ostream& err_;
  bool on_, tty_ = false;
  int total_;
  Clock::time_point start_ = Clock::now(), last_{};
};

struct Counters {
  int done = 0, failed = 0, skipped = 0, computed = 0;
};

struct SceneJob {
  io::Scene scene;
  std::vector<size_t> frames;  // indices into scene.frames after --every
};

// One frame on its way through a scene: read (or found done by --resume), run through the
// model, written. Each stage fills its part; `error` set by any stage fails the frame.
struct FrameJob {
  size_t k = 0;  // index into SceneJob::frames
  std::string id;
  bool resumed = false;  // done by an earlier run: `rec` read from its meta record
  FrameRecord rec;
  io::LoadedFrame frame;
  double load_ms = 0;
  bool computed = false;  // the network ran it
  Result result;
  long ego_prev = -1;  // the frame whose features the State held when this one ran (-1 none)
  std::string error;
};

// The ego-motion chain as the model stage hands it from one frame to the next.
struct Chain {
  long net_prev = -1;         // the frame whose features the State holds for ego-motion
  bool prev_resumed = false;  // the previous frame was skipped by --resume
};

// A State and what goes with it; with frames in flight, one per frame run at once.
struct ModelLane {
  std::unique_ptr<State> state;
  std::vector<float> empty_grid;
  // Called on the lane's thread when the model reports the end of a frame's 2D part.
  std::function<void()> at_2d_end;
};

// What the stages of one scene share. The reader fills nothing here; the model stage alone
// owns `chain` (one frame at a time), the writer stage alone `done` .. `last_done`.
struct SceneRun {
  SceneRun(const SceneJob& j, const std::string& dir) : job(j), paths{dir} {}
  const SceneJob& job;
  Paths paths;
  io::Trajectory traj;
  std::string traj_error;
  Chain chain;
  std::vector<FrameRecord> done;
  std::vector<std::pair<std::string, std::string>> failed;
  int resumed = 0;
  long last_done = -1;  // the last frame appended to `done`
};

class Runner {
 public:
  // `window`: opened by the model's progress callback when a frame's 2D part ends.
  // `lanes`: frames run at once (frames_in_flight), the model's threads split between them.
  Runner(const RunOptions& o, std::shared_ptr<const Model> m, Tasks t, std::ostream& err, int total,
         IoWindow& window, int lanes)
      : opts_(o), model_(std::move(m)), tasks_(t), err_(err), progress_(err, o.progress, total),
        window_(window), lanes_(size_t(lanes)) {
    const int threads = model_->threads();
    for (int i = 0; i < lanes; ++i) {
      lanes_[i].state = model_->new_state();
      if (lanes > 1) lanes_[i].state->set_threads(threads / lanes + (i < threads % lanes ? 1 : 0));
    }
  }

  bool run_scene(const SceneJob& job);  // false if some frame failed
  const Counters& counters() const { return n_; }
  void finish_progress() { progress_.update(n_.done, n_.failed, n_.skipped, n_.computed, "end", true); }

 private:
  // The three stages of a frame, in this order for every frame of a scene; each may run on
  // its own thread (read_frame and write_outputs never touch the State).
  FrameJob read_frame(const SceneRun& s, size_t k) const;
  void run_model(SceneRun& s, FrameJob& j, ModelLane& lane, Chain& chain);
  void write_outputs(SceneRun& s, FrameJob& j);
  void run_frames_serial(SceneRun& s);
  void run_frames_pipelined(SceneRun& s);
  void run_frames_in_flight(SceneRun& s);

  void write_frame(const Paths& p, const io::LoadedFrame& f, const Result& r, const std::string& id);
  bool frame_complete(const Paths& p, const std::string& id, FrameRecord& rec) const;
  bool finish_scene(const SceneJob& job, const Paths& p, const std::vector<FrameRecord>& done,
                    const std::vector<std::pair<std::string, std::string>>& failed, int resumed,
                    double seconds);

  const RunOptions& opts_;
  std::shared_ptr<const Model> model_;
  Tasks tasks_;
  std::ostream& err_;
  Progress progress_;
  IoWindow& window_;
  std::vector<ModelLane> lanes_;  // lanes_[0] alone without frames in flight
  Counters n_;
};

// A frame counts as done only when every output it should have is there and sound: the meta
// record for these weights and tasks, PNGs that decode at the model's size, box JSON that
// parses, a vis panel that decodes, a PLY with its header. Anything else is redone.
bool Runner::frame_complete(const Paths& p, const std::string& id, FrameRecord& rec) const {
  if (!read_meta(p.meta(id), tasks_, model_->checksum(), rec) || rec.image_id != id) return false;
  const int W = model_->input_width(), H = model_->input_height();
  try {
    if (tasks_.has(Task::Depth)) io::check_image_file(p.depth(id), W, H);
    if (tasks_.has(Task::Seg)) io::check_image_file(p.seg(id), W, H);
    if (tasks_.has(Task::Det)) io::read_boxes_json(p.boxes(id), nullptr);
    if (!opts_.no_vis) io::check_image_file(p.vis(id), 0, 0);
  } catch (const std::exception&) {
    return false;
  }
  if (opts_.save_points) {
    std::ifstream ply(p.points(id), std::ios::binary);
    char magic[4] = {};
    if (!ply.read(magic, 4) || std::string(magic, 4) != "ply\n") return false;
  }
  return true;
}

// NaN or Inf in an output is an error for the frame: nothing of it is written as a result.
void check_finite(const Result& r) {
  auto finite = [](auto first, auto last) { return std::all_of(first, last, [](double v) { return std::isfinite(v); }); };
  auto fail = [](const char* what) { throw io::FrameError(std::string("non-finite values in the network's ") + what); };
  if (!finite(r.depth.begin(), r.depth.end())) fail("depth");
  for (const Person& p : r.people) {
    const float box[5] = {p.x1, p.y1, p.x2, p.y2, p.score};
    if (!finite(box, box + 5)) fail("people");
    for (const Keypoint& k : p.keypoints)
      if (!std::isfinite(k.x) || !std::isfinite(k.y) || !std::isfinite(k.score)) fail("keypoints");
  }
  for (const Box3D& b : r.boxes)
    if (!std::isfinite(b.score) || !finite(b.centroid.begin(), b.centroid.end()) ||
        !finite(b.axes.begin(), b.axes.end()) || !finite(b.lengths.begin(), b.lengths.end()))
      fail("3D boxes");
  if (r.has_ego && !finite(r.ego.begin(), r.ego.end())) fail("ego-motion");
}

void Runner::write_frame(const Paths& p, const io::LoadedFrame& f, const Result& r, const std::string& id) {
  // Per-frame files are atomic but not fsynced (io::Durability): --resume re-checks them all.
  constexpr io::Durability kFrame = io::Durability::RenameOnly;
  if (tasks_.has(Task::Depth)) io::write_depth_png(p.depth(id), r.depth.data(), r.width, r.height, kFrame);
  if (tasks_.has(Task::Seg)) io::write_labels_png(p.seg(id), r.labels.data(), r.width, r.height, kFrame);
  if (tasks_.has(Task::Det)) io::write_boxes_json(p.boxes(id), r.boxes, model_->det_class_names(), id, kFrame);
  if (!opts_.no_vis) {
    io::PanelInput v;
    v.rgb = f.rgb.data();
    v.width = f.width;
    v.height = f.height;
    v.depth = r.depth.empty() ? nullptr : r.depth.data();
    v.labels = r.labels.empty() ? nullptr : r.labels.data();
    v.people = tasks_.has(Task::Pose) ? &r.people : nullptr;
    v.boxes = tasks_.has(Task::Det) ? &r.boxes : nullptr;
    v.det_class_names = &model_->det_class_names();
    v.fx = f.fx, v.fy = f.fy, v.cx = f.cx, v.cy = f.cy;
    v.has_pose = f.pose.valid;
    v.pose = f.pose.cam_to_world;
    v.max_depth = model_->max_depth();
    v.title = id;
    v.random_weights = model_->random_init();
    v.seg_class_names = &model_->seg_class_names();
    v.min_score = opts_.vis_min_score;
    v.max_boxes = opts_.vis_max_boxes;
    v.max_people = opts_.vis_max_people;
    io::write_panel_jpg(p.vis(id), v, kFrame);
  }
  if (opts_.save_points) {
    std::vector<float> xyz;
    std::vector<uint8_t> rgb;
    io::cloud_from_depth(r.depth.data(), f.rgb.data(), f.width, f.height, f.fx, f.fy, f.cx, f.cy,
                         f.pose.valid ? &f.pose.cam_to_world : nullptr, 0.f, model_->max_depth(), 1,
                         xyz, rgb);
    io::write_points_ply(p.points(id), xyz, rgb);
  }
}

FrameJob Runner::read_frame(const SceneRun& s, size_t k) const {
  const io::Scene& sc = s.job.scene;
  const io::FrameRef& fr = sc.frames[s.job.frames[k]];
  FrameJob j;
  j.k = k;
  j.id = sc.video_id + "_" + fr.ts;
  if (opts_.resume && frame_complete(s.paths, j.id, j.rec)) {
    j.resumed = true;
    return j;
  }
  try {
    if (!s.traj_error.empty()) throw io::FrameError(s.traj_error);
    const auto t0 = Clock::now();
    j.frame = io::load_frame(sc, fr, s.traj, model_->input_width(), model_->input_height(),
                             opts_.allow_missing_pose, kReadConfidence);
    j.load_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  } catch (const std::exception& e) {
    j.error = e.what();
  }
  return j;
}

// The lane's at_2d_end while its thread runs a frame's main model call (the model's progress
// callback, on that thread, calls it: see cmd_run).
thread_local const std::function<void()>* t_at_2d_end = nullptr;

void call_at_2d_end() {
  if (const std::function<void()>* f = t_at_2d_end) {
    t_at_2d_end = nullptr;  // once per frame
    (*f)();
  }
}

// Runs frame j on `lane` after the frame before it, whose chain is `chain` (left as the next
// frame takes it). The lane's at_2d_end, if set, is called on this thread when the frame's 2D
// part is done: its features are final then, and its chain would be {j.k, false} if it succeeds.
void Runner::run_model(SceneRun& s, FrameJob& j, ModelLane& lane, Chain& chain) {
  const io::Scene& sc = s.job.scene;
  State& state = *lane.state;
  const long k = long(j.k);
  const bool after_resumed = chain.prev_resumed;
  chain.prev_resumed = j.resumed;
  if (j.resumed || !s.traj_error.empty()) return;
  // Ego-motion needs the previous frame's features: after a frame skipped by --resume, run
  // that frame through the ego-motion path first.
  if (tasks_.has(Task::Ego) && after_resumed) {
    try {
      io::LoadedFrame prev = io::load_frame(sc, sc.frames[s.job.frames[k - 1]], s.traj, model_->input_width(),
                                            model_->input_height(), opts_.allow_missing_pose, kReadConfidence);
      model_->run(io::as_model_frame(prev, lane.empty_grid), Task::Ego, state);
      chain.net_prev = k - 1;
    } catch (const std::exception&) {
      state.reset();
      chain.net_prev = -1;
    }
  }
  if (!j.error.empty()) return;  // not read
  j.ego_prev = chain.net_prev;
  try {
    struct Hook {  // only for this call, and cleared also when it throws
      explicit Hook(const std::function<void()>& f) { t_at_2d_end = f ? &f : nullptr; }
      ~Hook() { t_at_2d_end = nullptr; }
    } hook(lane.at_2d_end);
    j.result = model_->run(io::as_model_frame(j.frame, lane.empty_grid), tasks_, state);
    j.computed = true;
    chain.net_prev = k;
    check_finite(j.result);
  } catch (const std::exception& e) {
    state.reset();  // the State may hold half a frame, or a frame that will not be written
    chain.net_prev = -1;
    j.error = e.what();
  }
}

void Runner::write_outputs(SceneRun& s, FrameJob& j) {
  if (j.resumed) {
    s.done.push_back(j.rec);
    s.last_done = long(j.k);
    ++s.resumed;
    ++n_.skipped;
    progress_.update(n_.done, n_.failed, n_.skipped, n_.computed, s.job.scene.video_id);
    return;
  }
  if (j.computed) ++n_.computed;
  if (j.error.empty()) {
    Result& r = j.result;
    // The motion from a frame that then failed (and so is not in the trajectory) chains
    // onto nothing: the frame is written without it, as if the chain had broken there.
    if (r.has_ego && j.ego_prev != s.last_done) r.has_ego = false;
    try {
      const auto t_write = Clock::now();
      write_frame(s.paths, j.frame, r, j.id);
      r.timings.push_back({"io.read_frame", j.load_ms, 0});
      r.timings.push_back(
          {"io.write_outputs", std::chrono::duration<double, std::milli>(Clock::now() - t_write).count(), 0});
      FrameRecord& rec = j.rec;
      rec.image_id = j.id;
      rec.ts = s.job.scene.frames[s.job.frames[j.k]].ts;
      rec.people = r.people;
      rec.has_ego = r.has_ego;
      rec.ego = r.ego;
      rec.has_pose = j.frame.pose.valid;
      rec.pose = j.frame.pose.cam_to_world;
      rec.pose_missing = j.frame.pose_missing;
      rec.timings = r.timings;
      io::write_file_atomic(s.paths.meta(j.id), meta_text(rec, tasks_, model_->checksum()),
                            io::Durability::RenameOnly);  // re-checked by --resume like the rest
      s.done.push_back(rec);
      s.last_done = long(j.k);
      ++n_.done;
    } catch (const std::exception& e) {
      j.error = e.what();
    }
  }
  if (!j.error.empty()) {
    s.failed.emplace_back(j.id, j.error);
    ++n_.failed;
    err_ << (opts_.progress && ::isatty(2) ? "\r\033[K" : "") << "mmism run: frame " << j.id
         << " failed: " << j.error << "\n";
  }
  progress_.update(n_.done, n_.failed, n_.skipped, n_.computed, s.job.scene.video_id);
}

// --serial: one frame at a time, each stage after the other (the reference the pipelined
// run must match output for output).
void Runner::run_frames_serial(SceneRun& s) {
  for (size_t k = 0; k < s.job.frames.size(); ++k) {
    FrameJob j = read_frame(s, k);
    run_model(s, j, lanes_[0], s.chain);
    write_outputs(s, j);
  }
}

// The stage threads of a pipeline (reader, model lanes, writer): run() runs one stage; the
// first exception of any stage is kept for rethrow() after the join, and `stop` releases the
// other stages instead of leaving them waiting. `at_end` runs either way (closing the queue
// the stage feeds).
class StageGuard {
 public:
  explicit StageGuard(std::function<void()> stop) : stop_(std::move(stop)) {}
  void run(const std::function<void()>& stage, const std::function<void()>& at_end) {
    try {
      stage();
    } catch (...) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!failure_) failure_ = std::current_exception();
      }
      stop_();
    }
    at_end();
  }
  void rethrow() {
    if (failure_) std::rethrow_exception(failure_);
  }

 private:
  std::function<void()> stop_;
  std::mutex mutex_;
  std::exception_ptr failure_;
};

// Reading frame k+1 and writing frame k-1 overlap the model's run of frame k: a reader and a
// writer thread around this one, which alone uses the State. Frames pass every stage in
// order, so done/failed and everything built from them come out as in the serial run. The
// reader and writer start each frame's work only while the window is open (io_window.h).
void Runner::run_frames_pipelined(SceneRun& s) {
  BoundedQueue<FrameJob> to_model(2), to_writer(2);
  // A stage that ends closes the queue it feeds; one that throws (nothing per frame does)
  // closes both, which stops the others instead of leaving them waiting.
  StageGuard guard([&] {
    to_model.close();
    to_writer.close();
  });
  auto guarded = [&](BoundedQueue<FrameJob>& feeds, const std::function<void()>& stage) {
    guard.run(stage, [&] { feeds.close(); });
  };
  std::thread reader([&] {
    guarded(to_model, [&] {
      for (size_t k = 0; k < s.job.frames.size(); ++k) {
        window_.wait();
        if (!to_model.push(read_frame(s, k))) return;
      }
    });
  });
  std::thread writer([&] {
    guarded(to_model, [&] {  // nothing after it: a failure here must stop the reader too
      while (std::optional<FrameJob> j = to_writer.pop()) {
        window_.wait();
        write_outputs(s, *j);
      }
    });
  });
  guarded(to_writer, [&] {
    while (std::optional<FrameJob> j = to_model.pop()) {
      {
        // Without the 3D branch the 2D part is the whole frame: no window to wait for.
        if (tasks_.has(Task::Det)) window_.close();
        struct Reopen {
          IoWindow& w;
          ~Reopen() { w.open(); }  // also when the run throws
        } reopen{window_};
        run_model(s, *j, lanes_[0], s.chain);
      }
      if (!to_writer.push(std::move(*j))) return;
    }
  });
  reader.join();
  writer.join();
  guard.rethrow();
}

// Frames in flight: frame k runs on lane k mod L, each lane a State on its own thread with its
// share of the model's threads, beside one reader and one writer thread. Frame k starts once
// frame k-1's 2D part is done (or it did not run): its lane then hands over the ego-motion
// chain and features (Chain, State::copy_sequence_to) through `turn`, and the next frame's
// lane takes them before it starts. So consecutive frames overlap by their 3D parts, the
// chain is the serial one, and the writer takes the frames in order. Why: at two threads
// two one-thread frames side by side make more frames per second than one two-thread frame
// (no barriers, and an I/O burst that pre-empts a model thread stalls no other thread), at
// the price of about twice the latency (docs/performance.md "Batch runs").
// A frame whose 3D part fails after the handover fails alone: the writer drops the next
// frame's ego-motion from it, as the serial run, which resets the State, never computes it.
void Runner::run_frames_in_flight(SceneRun& s) {
  const size_t L = lanes_.size(), n = s.job.frames.size();
  std::vector<std::unique_ptr<BoundedQueue<FrameJob>>> to_lane, to_writer;
  for (size_t i = 0; i < L; ++i) {
    to_lane.push_back(std::make_unique<BoundedQueue<FrameJob>>(1));
    to_writer.push_back(std::make_unique<BoundedQueue<FrameJob>>(2));
  }
  struct Handover {
    std::mutex mutex;
    std::condition_variable changed;
    size_t turn = 0;  // the frame that may start
    bool stopped = false;
    Chain chain;                  // as the frame `turn` takes it
    std::vector<float> features;  // the State's sequence for it (empty: none, as at the start)
  } h;
  StageGuard guard([&] {  // also wakes a lane waiting for its turn
    {
      std::lock_guard<std::mutex> lock(h.mutex);
      h.stopped = true;
    }
    h.changed.notify_all();
    for (auto& q : to_lane) q->close();
    for (auto& q : to_writer) q->close();
  });
  std::thread reader([&] {
    guard.run(
        [&] {
          for (size_t k = 0; k < n; ++k)
            if (!to_lane[k % L]->push(read_frame(s, k))) return;
        },
        [&] { for (auto& q : to_lane) q->close(); });
  });
  std::thread writer([&] {
    guard.run(
        [&] {
          for (size_t k = 0; k < n; ++k) {
            std::optional<FrameJob> j = to_writer[k % L]->pop();
            if (!j) return;
            write_outputs(s, *j);
          }
        },
        [] {});
  });
  auto lane_body = [&](size_t i) {
    ModelLane& lane = lanes_[i];
    guard.run(
        [&] {
          while (std::optional<FrameJob> j = to_lane[i]->pop()) {
            Chain chain;
            {
              std::unique_lock<std::mutex> lock(h.mutex);
              h.changed.wait(lock, [&] { return h.stopped || h.turn == j->k; });
              if (h.stopped) return;
              chain = h.chain;
              lane.state->set_sequence(h.features);
            }
            bool handed = false;
            auto hand_over = [&](const Chain& next) {
              {
                std::lock_guard<std::mutex> lock(h.mutex);
                h.chain = next;
                lane.state->copy_sequence_to(h.features);
                h.turn = j->k + 1;
              }
              h.changed.notify_all();
              handed = true;
            };
            lane.at_2d_end = [&] { hand_over(Chain{long(j->k), false}); };
            run_model(s, *j, lane, chain);
            lane.at_2d_end = nullptr;
            if (!handed) hand_over(chain);
            if (!to_writer[i]->push(std::move(*j))) return;
          }
        },
        [&] { to_writer[i]->close(); });
  };
  std::vector<std::thread> others;
  for (size_t i = 1; i < L; ++i) others.emplace_back(lane_body, i);
  lane_body(0);
  for (auto& t : others) t.join();
  reader.join();
  writer.join();
  guard.rethrow();
}

bool Runner::run_scene(const SceneJob& job) {
  const io::Scene& sc = job.scene;
  SceneRun s(job, opts_.out + "/" + sc.video_id);
  const Paths& p = s.paths;
  io::make_dirs(p.dir);
  const SceneLock lock(p.dir);
  if (opts_.overwrite) remove_outputs(p.dir);
  remove_stale_temps(p.dir);
  io::make_dirs(p.dir + "/meta");
  if (tasks_.has(Task::Depth)) io::make_dirs(p.dir + "/depth");
  if (tasks_.has(Task::Seg)) io::make_dirs(p.dir + "/seg");
  if (tasks_.has(Task::Det)) io::make_dirs(p.dir + "/boxes");
  if (!opts_.no_vis) io::make_dirs(p.dir + "/vis");
  if (opts_.save_points) io::make_dirs(p.dir + "/points");

  const auto t0 = Clock::now();
  if (!sc.traj_path.empty()) {
    try {
      s.traj = io::Trajectory::load(sc.traj_path);
    } catch (const std::exception& e) {
      s.traj_error = e.what();
    }
  }
  lanes_[0].state->reset();  // with frames in flight the handover starts empty
  if (opts_.serial) run_frames_serial(s);
  else if (lanes_.size() > 1) run_frames_in_flight(s);
  else run_frames_pipelined(s);
  const bool written = finish_scene(job, p, s.done, s.failed, s.resumed,
                                    std::chrono::duration<double>(Clock::now() - t0).count());
  progress_.update(n_.done, n_.failed, n_.skipped, n_.computed, sc.video_id, false);
  return s.failed.empty() && written;
}

// poses.json and egomotion.traj are each written on their own: one failing (a full disk) is
// recorded in summary.json, which is written regardless. False if any of them failed.
bool Runner::finish_scene(const SceneJob& job, const Paths& p, const std::vector<FrameRecord>& done,
                          const std::vector<std::pair<std::string, std::string>>& failed, int resumed,
                          double seconds) {
  const io::Scene& sc = job.scene;
  json write_errors = json::array();
  auto attempt = [&](const std::function<void()>& write) {
    try {
      write();
    } catch (const std::exception& e) {
      write_errors.push_back(e.what());
      err_ << (opts_.progress && ::isatty(2) ? "\r\033[K" : "") << "mmism run: scene " << sc.video_id
           << ": " << e.what() << "\n";
    }
  };
  if (tasks_.has(Task::Pose)) {
    std::vector<io::PoseRecord> recs;
    for (const auto& r : done)
      for (const auto& person : r.people) recs.push_back({r.image_id, person});
    attempt([&] { io::write_poses_json(p.dir + "/poses.json", recs); });
  }
  if (tasks_.has(Task::Ego)) {
    std::vector<io::TrajEntry> entries;
    bool have = false;
    std::array<double, 16> W{};
    for (const auto& r : done) {
      if (have && r.has_ego) {
        W = io::multiply(io::rigid_from_axis_angle(r.ego), W);
      } else if (r.has_pose) {
        W = io::invert_rigid(r.pose);
      } else if (!have) {
        W = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
      }
      have = true;
      entries.push_back({r.ts, W});
    }
    attempt([&] { io::write_traj(p.dir + "/egomotion.traj", entries); });
  }
  // Per-stage means over every done frame (this run's and resumed ones), in first-seen order.
  std::vector<std::string> order;
  std::map<std::string, std::pair<double, double>> sum;  // ms, gflop
  std::map<std::string, int> count;
  for (const auto& r : done)
    for (const auto& t : r.timings) {
      if (!sum.count(t.name)) order.push_back(t.name);
      sum[t.name].first += t.ms;
      sum[t.name].second += t.gflop;
      ++count[t.name];
    }
  json stages = json::array();
  for (const auto& name : order) {
    double ms = sum[name].first / count[name], gf = sum[name].second / count[name];
    stages.push_back({{"name", name}, {"ms", ms}, {"gflop", gf}, {"frames", count[name]}});
  }
  json done_ids = json::array(), failed_list = json::array(), without_pose = json::array();
  for (const auto& r : done) {
    done_ids.push_back(r.image_id);
    if (r.pose_missing) without_pose.push_back(r.image_id);
  }
  for (const auto& f : failed) failed_list.push_back({{"image_id", f.first}, {"reason", f.second}});
  int computed = int(done.size()) - resumed;
  json j = {{"video_id", sc.video_id},
            {"scene_dir", sc.dir},
            {"weights", model_->source()},
            {"weights_checksum", model_->checksum()},
            {"random_init", model_->random_init()},
            {"tasks", tasks_.str()},
            {"every", opts_.every},
            {"frames_in_flight", lanes_.size()},  // at once, each on its share of the threads
            {"shard", std::to_string(opts_.shard_index) + "/" + std::to_string(opts_.shard_count)},
            {"frames_selected", job.frames.size()},
            {"frames_done", done.size()},
            {"frames_failed", failed.size()},
            {"frames_resumed", resumed},
            {"done", done_ids},
            {"failed", failed_list},
            {"frames_without_pose", without_pose},  // --allow-missing-pose: camera coordinates
            {"write_errors", write_errors},
            {"stage_ms_mean", stages},
            {"seconds", seconds},
            {"frames_per_second", seconds > 0 ? computed / seconds : 0.0},
            {"mmism_version", "0.1.0"}};
  io::write_file_atomic(p.dir + "/summary.json", j.dump(1) + "\n");
  return write_errors.empty();
}

}  // namespace

int cmd_run(const RunOptions& opts, std::ostream& out, std::ostream& err) {
  io::set_image_threads(1);
  io::set_max_image_pixels(opts.max_image_pixels);
  IoWindow io_window;  // before the model: its progress callback refers to it
  std::shared_ptr<const Model> model;
  Options mo;
  // The window opens when the 2D part ends, or earlier when the model says that its threads
  // wait for no barrier of each other until then (the part "network2d.lanes").
  // With frames in flight the end of the 2D part also hands the ego-motion chain to the next
  // frame (call_at_2d_end: only on a lane's thread, during its frame's main run).
  mo.progress = [&io_window](const std::string& part, double) {
    if (part == "network2d" || part == "network2d.lanes") io_window.open();
    if (part == "network2d") call_at_2d_end();
    return true;
  };
  mo.threads = opts.threads;
  mo.adapt_threads = !opts.fixed_threads;
  mo.memory_limit_mb = opts.memory_limit_mb;
  try {
    model = Model::load(opts.weights, mo);
  } catch (const std::exception& e) {
    err << "mmism run: " << e.what() << "\n";
    return kUsage;
  }
  // Frames in flight: auto is 2 at exactly two threads (measured there: docs/performance.md
  // "Batch runs"), else 1; --serial runs one.
  const int threads = model->threads();
  int lanes = opts.frames_in_flight > 0 ? opts.frames_in_flight : (threads == 2 ? 2 : 1);
  if (opts.serial) lanes = 1;
  if (lanes > threads) {
    err << "mmism run: --frames-in-flight " << lanes << " needs at least as many threads (--threads "
        << threads << ")\n";
    return kUsage;
  }
  Tasks tasks = model->available_tasks();
  if (!opts.tasks.empty()) {
    try {
      tasks = Tasks::parse(opts.tasks);
    } catch (const std::exception& e) {
      err << "mmism run: --tasks: " << e.what() << "\n";
      return kUsage;
    }
    Tasks have = model->available_tasks();
    const Tasks miss = tasks.without(have);
    if (miss.any()) {
      err << "mmism run: " << opts.weights << " has no " << miss.str() << " (it holds "
          << have.str() << ")\n";
      return kUsage;
    }
  }
  if (opts.save_points && !tasks.has(Task::Depth) && !tasks.has(Task::Det)) {
    err << "mmism run: --save-points needs the depth or det task\n";
    return kUsage;
  }
  if (opts.every < 1) {
    err << "mmism run: --every must be >= 1\n";
    return kUsage;
  }

  // Scenes from every input, sorted by video id; the same id twice would mix outputs.
  std::vector<io::Scene> scenes;
  for (const auto& in : opts.inputs) {
    try {
      auto found = io::find_scenes(in);
      scenes.insert(scenes.end(), found.begin(), found.end());
    } catch (const std::exception& e) {
      err << "mmism run: " << e.what() << "\n";
      return kUsage;
    }
  }
  std::sort(scenes.begin(), scenes.end(),
            [](const io::Scene& a, const io::Scene& b) { return a.video_id < b.video_id; });
  for (size_t i = 1; i < scenes.size(); ++i)
    if (scenes[i].video_id == scenes[i - 1].video_id) {
      if (scenes[i].dir == scenes[i - 1].dir) {
        scenes.erase(scenes.begin() + i);
        --i;
        continue;
      }
      err << "mmism run: video id " << scenes[i].video_id << " appears twice (" << scenes[i - 1].dir
          << ", " << scenes[i].dir << ")\n";
      return kUsage;
    }
  if (scenes.empty()) {
    err << "mmism run: no scenes found\n";
    return kUsage;
  }
  std::vector<SceneJob> jobs;
  int total = 0;
  for (size_t k = 0; k < scenes.size(); ++k) {
    if (int(k % opts.shard_count) != opts.shard_index) continue;
    SceneJob job{scenes[k], {}};
    for (size_t i = 0; i < job.scene.frames.size(); i += opts.every) job.frames.push_back(i);
    total += int(job.frames.size());
    jobs.push_back(std::move(job));
  }
  try {
    io::make_dirs(opts.out);
    // Unwritable --out (read-only, full) and outputs of other weights: usage errors, before any frame.
    claim_output_dir(opts.out, opts.weights, model->checksum(), tasks.str(), opts.overwrite);
  } catch (const std::exception& e) {
    err << "mmism run: " << e.what() << "\n";
    return kUsage;
  }
  if (opts.shard_count > 1)
    err << "mmism run: shard " << opts.shard_index << "/" << opts.shard_count << ": " << jobs.size()
        << " of " << scenes.size() << " scenes\n";

  Runner runner(opts, model, tasks, err, total, io_window, lanes);
  bool all_ok = true;
  for (const auto& job : jobs) {
    try {
      all_ok = runner.run_scene(job) && all_ok;
    } catch (const std::exception& e) {
      // Output folder trouble (not one frame's): the scene cannot be written.
      err << "mmism run: scene " << job.scene.video_id << ": " << e.what() << "\n";
      all_ok = false;
    }
  }
  runner.finish_progress();
  const Counters& n = runner.counters();
  out << "mmism run: " << n.done << " frames done, " << n.failed << " failed, ";
  if (opts.resume) out << n.skipped << " already done (--resume), ";  // skipping happens only then
  out << jobs.size() << " scene(s) -> " << opts.out << "\n";
  return all_ok ? kOk : kSomeFailed;
}

}  // namespace mmism::cli
