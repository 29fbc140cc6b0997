// The public Model: reads a weights file, builds the 2D network and (for "det") the 3D branch,
// validates frames, prepares the inputs of docs/model.md §0 and fills Result.
#include <algorithm>
#include <cmath>
#include <new>
#include <sstream>
#include <thread>

#include <mmism/mmism.h>
#include "src/model/model_impl.h"
#include "src/model/side_by_side.h"
#include "src/runtime/stage_timer.h"
#include "src/weights/weights_file.h"
#include "src/weights/model_limits.h"

namespace mmism {

const char* version() { return MMISM_VERSION_STRING; }

namespace {

Tasks tasks_from_config(const Config& cfg) {
  Tasks t;
  for (const auto& name : cfg.tasks) {
    if (name == "depth") t |= Task::Depth;
    else if (name == "seg") t |= Task::Seg;
    else if (name == "pose") t |= Task::Pose;
    else if (name == "det") t |= Task::Det;
    else if (name == "ego") t |= Task::Ego;
  }
  return t;
}

std::unique_ptr<detail::ModelImpl> build(WeightsFile weights, const Options& opts) {
  auto impl = std::make_unique<detail::ModelImpl>();
  impl->source = weights.source();
  impl->log = opts.log;
  impl->progress = opts.progress;
  impl->checksum = weights.checksum();
  const auto ri = weights.metadata().find("random_init");
  impl->random_init = ri != weights.metadata().end() && ri->second == "true";
  impl->config_text = weights.config_json();
  impl->cfg = parse_config(impl->config_text, weights.source());
  const Config& cfg = impl->cfg;
  check_config_runnable(cfg, weights.source());
  check_memory_estimate(cfg, weights.file_size(), opts.memory_limit_mb, weights.source());
  check_tensors_finite(weights);
  if (cfg.input_height % 32 != 0 || cfg.input_width % 32 != 0 || cfg.input_height <= 0 ||
      cfg.input_width <= 0)
    throw Error(weights.source() + ": config input size " + std::to_string(cfg.input_width) + "x" +
                std::to_string(cfg.input_height) + " is not a positive multiple of 32");
  impl->available = tasks_from_config(cfg);
  if (!impl->available.any())
    throw Error(weights.source() + ": the config lists no known task (depth, seg, pose, det, ego)");
  int hw = static_cast<int>(std::thread::hardware_concurrency());
  impl->threads = opts.threads > 0 ? opts.threads : std::max(1, hw);
  impl->adapt_threads = opts.adapt_threads;
  impl->net2d = std::make_unique<Network2D>(weights, cfg);
  if (impl->available.has(Task::Det)) impl->det3d = std::make_unique<Detector3D>(weights, cfg);
  weights.check_all_used();
  std::ostringstream msg;
  msg << "loaded " << weights.source() << ": tasks " << impl->available.str() << ", "
      << weights.tensor_count() << " tensors, checksum " << impl->checksum << ", "
      << impl->threads << " thread(s)";
  impl->say(LogLevel::Info, msg.str());
  // The WeightsFile (the whole file's bytes) is dropped on return: the layers hold their own,
  // possibly folded, float32 copies.
  return impl;
}

// Runs f, letting mmism::Error and std::bad_alloc through and turning any other exception
// (shape or value problems found deeper down: invalid_argument, ...) into an Error that says
// where: "<context>: <what>".
template <class F>
auto with_model_errors(const std::string& context, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(context + ": " + e.what());
  }
}

template <class F>
std::unique_ptr<detail::ModelImpl> load_guarded(const std::string& what, F&& open) {
  return with_model_errors(what, [&] {
    try {
      return open();
    } catch (const WeightsError& e) {
      throw Error(e.what());  // already names the file and the tensor
    }
  });
}

bool finite(double v) { return std::isfinite(v); }

// Highest score first, ties in decode order. An insertion sort: stable like std::stable_sort
// but without its temporary buffer (run() allocates nothing once the Result has its capacity);
// there are at most the pose head's top-K people.
void sort_by_score(std::vector<Person>& people) {
  for (size_t i = 1; i < people.size(); ++i) {
    Person p = people[i];
    size_t j = i;
    for (; j > 0 && people[j - 1].score < p.score; --j) people[j] = people[j - 1];
    people[j] = p;
  }
}

std::string task_list(Tasks t) { return t.any() ? t.str() : std::string("none"); }

// The 3D branch's input from the frame and the predicted depth (seg_prob is added later).
Det3DInput det_input(const Frame& frame, const Tensor& depth, int H, int W) {
  Det3DInput in;
  in.depth = ConstCHW(depth.data(), 1, H, W);
  in.rgb = frame.rgb;
  in.fx = frame.fx;
  in.fy = frame.fy;
  in.cx = frame.cx;
  in.cy = frame.cy;
  in.has_pose = frame.has_pose;
  in.pose = frame.pose;
  in.points = frame.points;
  in.num_points = frame.points ? frame.num_points : 0;
  return in;
}

const Tensor& predicted_depth(const Network2DState& s) {
  const Tensor* depth = Network2D::depth(s);
  if (!depth) throw Error("run: the 2D network produced no depth");
  return *depth;
}

// What the depth lane (lane 2) runs of the 3D branch after the depth head and det.sampling,
// beside the heads lane (lane 1: neck, seg, pose + decode, ego; ~15.6 ms at one thread):
// sa1's sequential start, FPS and the ball query's grid (~1.2 + 0.5 ms; the depth head ~13 ms).
// The rest of sa1 scales on the team. Moving the split: sa1's ball query (~2 ms, scales) fits
// the depth lane once the depth head is ~2 ms faster (kDepthLane.ball_query = true); whole
// SA layers (sa_layers) are far too long.
constexpr Det3DFront kDepthLane = {/*sa_layers=*/0, /*sample_next=*/true, /*ball_query=*/false};

// The rest of the 2D network after the backbones in two lanes of one thread each: the heads
// (lane 1, on the calling thread) beside the depth head and the start of the 3D branch (lane 2).
// Their timings keep their own wall ms, marked by lane.
void run_lanes(const detail::ModelImpl& m, const Frame& frame, const Net2DRequest& req,
               detail::StateImpl& s, Det3DInput& in, std::vector<StageTime>& timings) {
  const Config& cfg = m.cfg;
  const size_t first = timings.size();
  s.side_timings.clear();  // keeps its capacity: no allocation after the first frame
  side_by_side([&] { m.net2d->run_heads(req, *s.s2d, 1, &timings); },
               [&] {
                 m.net2d->run_depth(req, *s.s2d, 1, &s.side_timings);
                 in = det_input(frame, predicted_depth(*s.s2d), cfg.input_height, cfg.input_width);
                 m.det3d->run_front(in, *s.s3d, kDepthLane, 1, &s.side_timings);
               });
  for (size_t i = first; i < timings.size(); ++i) timings[i].lane = 1;
  for (const StageTime& t : s.side_timings) {
    timings.push_back(t);
    timings.back().lane = 2;
  }
}

}  // namespace

Model::Model(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Model::~Model() = default;

std::shared_ptr<const Model> Model::load(const std::string& path, const Options& opts) {
  return std::shared_ptr<const Model>(
      new Model(load_guarded(path, [&] { return build(WeightsFile::open(path), opts); })));
}

std::shared_ptr<const Model> Model::load_from_memory(const void* data, size_t size,
                                                     const Options& opts, const std::string& name) {
  if (!data || size == 0) throw Error(name + ": no data");
  return std::shared_ptr<const Model>(new Model(
      load_guarded(name, [&] { return build(WeightsFile::from_memory(data, size, name), opts); })));
}

Tasks Model::available_tasks() const { return impl_->available; }
const std::vector<std::string>& Model::seg_class_names() const { return impl_->cfg.seg_class_names; }
const std::vector<std::string>& Model::det_class_names() const { return impl_->cfg.det_class_names; }
int Model::input_width() const { return impl_->cfg.input_width; }
int Model::input_height() const { return impl_->cfg.input_height; }
float Model::max_depth() const { return impl_->cfg.max_depth; }
int Model::point_feature_dim() const { return impl_->cfg.point_feature_dim(); }
std::string Model::config_json() const { return impl_->config_text; }
std::string Model::checksum() const { return impl_->checksum; }
bool Model::random_init() const { return impl_->random_init; }
const std::string& Model::source() const { return impl_->source; }
int Model::threads() const { return impl_->threads; }

std::unique_ptr<State> Model::new_state() const {
  auto s = std::make_unique<State::Impl>();
  s->model = impl_.get();
  const Config& cfg = impl_->cfg;
  const int H = cfg.input_height, W = cfg.input_width;
  s->rgb.resize({1, 3, H, W});
  s->sparse.resize({1, 2, H / 4, W / 4});
  s->rgb_u8.resize({H, W, 3});
  s->K.resize({4});
  s->pose.resize({4, 4});
  s->s2d = impl_->net2d->make_state();
  if (impl_->det3d) s->s3d = impl_->det3d->make_state();
  return std::unique_ptr<State>(new State(std::move(s)));
}

State::State(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
State::~State() = default;

void State::reset() {
  if (impl_->s2d) Network2D::reset_sequence(*impl_->s2d);
}

void State::copy_sequence_to(std::vector<float>& out) const {
  out.clear();
  if (impl_->s2d) Network2D::copy_sequence(*impl_->s2d, out);
}

void State::set_sequence(const std::vector<float>& features) {
  if (!impl_->s2d || !Network2D::set_sequence(*impl_->s2d, features))
    throw Error("State::set_sequence: " + std::to_string(features.size()) +
                " floats do not fit this model's ego-motion features (" +
                (impl_->model->net2d ? "use copy_sequence_to of a State of the same Model" : "no 2D network") + ")");
}

void State::set_threads(int threads) { impl_->threads = std::max(0, threads); }
void State::set_adaptive_threads(bool on) { impl_->adapt = on ? 1 : 0; }

bool State::tensor(const std::string& name, std::vector<float>& data,
                   std::vector<int64_t>& shape) const {
  const Impl& s = *impl_;
  auto give = [&](const Tensor& t) {
    data.assign(t.data(), t.data() + t.numel());
    shape = t.shape();
    return true;
  };
  if (name.rfind("input.", 0) == 0) {
    if (!s.ran_2d) return false;
    if (name == "input.rgb") return give(s.rgb_u8);
    if (name == "input.sparse") return give(s.sparse);
    if (name == "input.K") return give(s.K);
    if (name == "input.pose") return s.had_pose && give(s.pose);
    return false;
  }
  if (s.ran_2d && s.s2d) {
    if (const Tensor* t = Network2D::stage(*s.s2d, name)) return give(*t);
    if (name == "head_seg.labels") {  // the labels are kept as bytes; dump wants [H, W] ints
      const auto* labels = Network2D::labels(*s.s2d);
      if (labels && !labels->empty()) {
        const Config& cfg = s.model->cfg;
        data.assign(labels->begin(), labels->end());
        shape = {cfg.input_height, cfg.input_width};
        return true;
      }
    }
    if (name == "head_depth.depth") {
      if (const Tensor* t = Network2D::depth(*s.s2d)) return give(*t);
    }
  }
  if (s.ran_3d && s.s3d) {
    if (const Tensor* t = Detector3D::stage(*s.s3d, name)) return give(*t);
  }
  return false;
}

Result Model::run(const Frame& frame, Tasks tasks, State& state) const {
  Result r;
  run(frame, tasks, state, r);
  return r;
}

void Model::run(const Frame& frame, Tasks tasks, State& state, Result& r) const {
  const Impl& m = *impl_;
  const Config& cfg = m.cfg;
  State::Impl& s = *state.impl_;
  if (s.model != impl_.get()) throw Error("run: this State was made by another Model");

  // --- Validate the request and the frame --------------------------------------------------
  if (!tasks.any()) throw Error("run: no task requested");
  const Tasks missing = tasks.without(m.available);
  if (missing.any())
    throw Error("run: task(s) " + missing.str() + " not in weights file " + m.source +
                " (it holds " + task_list(m.available) + ")");
  const int H = cfg.input_height, W = cfg.input_width;
  if (!frame.rgb) throw Error("run: frame.rgb is null");
  if (frame.width != W || frame.height != H)
    throw Error("run: frame is " + std::to_string(frame.width) + "x" +
                std::to_string(frame.height) + " but the model input is " + std::to_string(W) +
                "x" + std::to_string(H) + ": resize the image first (and scale K)");
  if ((frame.depth != nullptr) == (frame.sparse_grid != nullptr))
    throw Error(std::string("run: give exactly one of frame.depth and frame.sparse_grid (got ") +
                (frame.depth ? "both" : "neither") + ")");
  if (!finite(frame.fx) || !finite(frame.fy) || !finite(frame.cx) || !finite(frame.cy) ||
      !(frame.fx > 0) || !(frame.fy > 0))
    throw Error("run: bad intrinsics fx=" + std::to_string(frame.fx) + " fy=" +
                std::to_string(frame.fy) + " cx=" + std::to_string(frame.cx) + " cy=" +
                std::to_string(frame.cy) + " (need finite values, fx, fy > 0)");
  if (frame.has_pose) {
    for (double v : frame.pose)
      if (!finite(v)) throw Error("run: frame.pose has a non-finite entry");
  }
  const int d = cfg.point_feature_dim();
  if (frame.points) {
    if (frame.num_points <= 0)
      throw Error("run: frame.points given with num_points = " + std::to_string(frame.num_points));
    const int64_t n = int64_t(frame.num_points) * (3 + d);
    for (int64_t i = 0; i < n; ++i)
      if (!std::isfinite(frame.points[i]))
        throw Error("run: frame.points has a non-finite value at row " + std::to_string(i / (3 + d)));
  }

  // The team for this frame: the requested one, or fewer while that is faster (contention;
  // src/runtime/team_governor.h). The governor learns per stream and per set of tasks.
  const int requested = s.threads > 0 ? s.threads : m.threads;
  const bool adapt = s.adapt < 0 ? m.adapt_threads : s.adapt == 1;
  if (adapt && (s.governor.requested() != requested || s.governed_tasks != tasks.bits())) {
    s.governor.reset(requested);
    s.governed_tasks = tasks.bits();
  }
  const int threads = adapt ? s.governor.next() : requested;
  const bool depth = tasks.has(Task::Depth), seg = tasks.has(Task::Seg),
             pose = tasks.has(Task::Pose), det = tasks.has(Task::Det), ego = tasks.has(Task::Ego);
  // Empty what this run does not fill; clear() keeps the capacity for the next frame.
  r.width = W;
  r.height = H;
  r.depth.clear();
  r.labels.clear();
  r.people.clear();
  r.boxes.clear();
  r.has_ego = false;
  r.ego.fill(0.0);
  r.timings.clear();
  r.threads = threads;
  s.ran_2d = s.ran_3d = false;
  StageTimer timer(&r.timings);
  const auto t_start = std::chrono::steady_clock::now();

  with_model_errors("run", [&] {
    // --- Inputs (§0) ----------------------------------------------------------------------
    {
      auto scope = timer.scope("input");
      const int64_t plane = int64_t(H) * W;
      float* out = s.rgb.data();
      float* raw = s.rgb_u8.data();
      for (int c = 0; c < 3; ++c) {
        // (v/255 - mean)/std in three float steps, rounding like the reference's tensor ops.
        const float mean = cfg.rgb_mean[c], sd = cfg.rgb_std[c];
        for (int64_t i = 0; i < plane; ++i) out[c * plane + i] = (frame.rgb[i * 3 + c] / 255.f - mean) / sd;
      }
      for (int64_t i = 0; i < plane * 3; ++i) raw[i] = frame.rgb[i];
      const int gh = H / 4, gw = W / 4;
      float* sd = s.sparse.data();
      float* valid = sd + int64_t(gh) * gw;
      for (int rr = 0; rr < gh; ++rr)
        for (int cc = 0; cc < gw; ++cc) {
          float v = frame.depth ? frame.depth[int64_t(4 * rr + 2) * W + (4 * cc + 2)]
                                : frame.sparse_grid[int64_t(rr) * gw + cc];
          // 0, NaN, negative and beyond max_depth are missing returns.
          if (!(v > 0.f) || !(v <= cfg.max_depth)) v = 0.f;
          sd[rr * gw + cc] = v;
          valid[rr * gw + cc] = v > 0.f ? 1.f : 0.f;
        }
      s.K[0] = frame.fx;
      s.K[1] = frame.fy;
      s.K[2] = frame.cx;
      s.K[3] = frame.cy;
      s.had_pose = frame.has_pose;
      for (int i = 0; i < 16; ++i) s.pose[i] = static_cast<float>(frame.pose[i]);
    }

    // --- 2D network: exactly what the tasks need -------------------------------------------
    Net2DRequest req;
    req.depth = depth || det;
    req.seg = seg || (det && cfg.semantic_fusion);
    req.pose = pose;
    req.ego = ego;
    std::string why;
    if (!m.net2d->supports(req, &why))
      throw Error("run: weights file " + m.source + " cannot compute this request: " + why);
    // At two threads the depth head and the other heads, which gain little from a second
    // thread, run one thread each beside each other, the depth lane also the 3D branch's
    // start (run_lanes; docs/performance.md). With more threads each lane would need its own
    // team, a nested region: not done. With one thread, more, or no task for one lane, the
    // stages run one after the other on the whole team.
    const bool lanes = det && (req.seg || req.pose || req.ego) && threads == 2;
    Det3DInput in;
    m.net2d->run_backbones(as_chw(s.rgb), as_chw(s.sparse), req, *s.s2d, threads, &r.timings);
    if (lanes) {
      // From here to "network2d" the model's threads wait for no barrier of each other.
      m.report("network2d.lanes", 0.15);
      run_lanes(m, frame, req, s, in, r.timings);
      m.report("network2d.front", 0.25);
    } else {
      m.net2d->run_depth(req, *s.s2d, threads, &r.timings);
      m.report("network2d.front", det ? 0.25 : 0.6);
      if (det) in = det_input(frame, predicted_depth(*s.s2d), H, W);
      m.net2d->run_heads(req, *s.s2d, threads, &r.timings);
    }
    s.ran_2d = true;
    m.report("network2d", det ? 0.5 : 1.0);

    if (req.depth) {
      const Tensor* depth = Network2D::depth(*s.s2d);
      if (!depth) throw Error("run: the 2D network produced no depth");
      r.depth.assign(depth->data(), depth->data() + depth->numel());
    }
    if (seg) {
      const auto* labels = Network2D::labels(*s.s2d);
      if (!labels) throw Error("run: the 2D network produced no labels");
      r.labels.assign(labels->begin(), labels->end());
    }
    if (pose) {
      const auto* dets = Network2D::poses(*s.s2d);
      if (!dets) throw Error("run: the 2D network produced no pose detections");
      for (const PoseDetection& pd : *dets) {
        if (!(pd.score > cfg.pose_score_threshold)) continue;
        Person p;
        p.x1 = pd.x1;
        p.y1 = pd.y1;
        p.x2 = pd.x2;
        p.y2 = pd.y2;
        p.score = pd.score;
        for (int j = 0; j < 17; ++j) p.keypoints[j] = {pd.kps[2 * j], pd.kps[2 * j + 1], pd.kp_scores[j]};
        r.people.push_back(p);
      }
      sort_by_score(r.people);
    }
    if (ego) r.has_ego = Network2D::ego(*s.s2d, r.ego);

    // --- 3D branch ----------------------------------------------------------------------------
    if (det) {
      if (!lanes) m.det3d->run_front(in, *s.s3d, Det3DFront{}, threads, &r.timings);
      if (cfg.semantic_fusion) {
        const Tensor* prob = Network2D::seg_prob(*s.s2d);
        if (!prob) throw Error("run: semantic fusion needs the seg head's probabilities");
        in.seg_prob = as_chw(*prob);
      }
      m.det3d->run_rest(in, *s.s3d, threads, &r.timings);
      s.ran_3d = true;
      const std::vector<Box3D>& boxes = Detector3D::boxes(*s.s3d);
      r.boxes.assign(boxes.begin(), boxes.end());
      m.report("detector3d", 1.0);
    }
  });
  double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  double gflop = 0;
  for (const auto& st : r.timings)
    if (!is_overlapped_part(st.name)) gflop += st.gflop;
  r.timings.push_back({"total", total, gflop});
  if (adapt) s.governor.record(threads, total);
}

}  // namespace mmism
