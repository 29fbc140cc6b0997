// mmism.Model, mmism.State, mmism.Result: the C++ Model API with numpy in and out. run()
// releases the GIL; one Model serves many Python threads, each with its own State.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <sstream>

#include "tools/python/src/arrays.h"
#include "tools/python/src/bindings.h"
#include "tools/python/src/frame.h"

namespace mmism::py_binding {

namespace {

// Task names of a Tasks set, from its canonical string (the bool fields are about to change).
bool has_task(const Tasks& t, const std::string& name) {
  std::stringstream ss(t.str());
  for (std::string item; std::getline(ss, item, ',');)
    if (item == name) return true;
  return false;
}

py::tuple task_tuple(const Tasks& t) {
  py::list names;
  std::stringstream ss(t.str());
  for (std::string item; std::getline(ss, item, ',');) names.append(item);
  return py::tuple(names);
}

Tasks parse_tasks(const py::handle& obj, const Model& model) {
  if (obj.is_none()) return model.available_tasks();
  if (py::isinstance<py::str>(obj)) return Tasks::parse(obj.cast<std::string>());
  std::string joined;
  try {
    for (const auto& item : obj) joined += (joined.empty() ? "" : ",") + item.cast<std::string>();
  } catch (const py::error_already_set&) {
    throw Error("run: tasks must be a str like \"depth,seg\" or a list of task names");
  } catch (const py::cast_error&) {
    throw Error("run: tasks must be a str like \"depth,seg\" or a list of task names");
  }
  return Tasks::parse(joined);
}

// The State of one stream. Holds its Model, so closing the Python Model leaves it usable;
// `busy` turns a second concurrent run on the same State into an error instead of a data race.
struct PyState {
  std::shared_ptr<const Model> model;
  std::unique_ptr<State> state;
  std::atomic<bool> busy{false};

  struct Claim {
    explicit Claim(PyState& s) : s_(s) {
      if (s_.busy.exchange(true))
        throw Error("State is in use by a run on another thread: give each thread its own "
                    "State (Model.new_state())");
    }
    ~Claim() { s_.busy.store(false); }
    PyState& s_;
  };
};

class PyModel {
 public:
  PyModel(const std::string& path, int threads) : path_(path) {
    if (threads < 0) throw Error("Model: threads must be >= 0 (0 = all cores), got " + std::to_string(threads));
    Options o;
    o.threads = threads;
    py::gil_scoped_release unlocked;  // reading and checking the weights file
    model_ = Model::load(path, o);
  }
  // The model, or Error once closed. Copied under the GIL by every method, so close() during
  // a run on another thread only drops this reference.
  std::shared_ptr<const Model> get() const {
    if (!model_) throw Error(path_ + ": the Model is closed");
    return model_;
  }
  void close() { model_.reset(); }
  bool closed() const { return !model_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::shared_ptr<const Model> model_;
};

struct PyResult {
  std::string tasks;
  int width = 0, height = 0;
  py::object depth = py::none(), labels = py::none(), people = py::none(), boxes = py::none(),
             ego = py::none();
  py::list timings;
};

// Inputs of one run, checked and held (as C-contiguous numpy arrays) while the GIL is released.
struct RunInputs {
  py::array_t<uint8_t, py::array::c_style> rgb;
  py::array_t<float, py::array::c_style> depth, sparse_grid, points;
  Frame frame;
};

void read_K(const py::handle& obj, Frame& f) {
  if (obj.is_none()) throw Error("run: K=(fx, fy, cx, cy) is required");
  auto k = py::array_t<double, py::array::forcecast>::ensure(obj);  // null if not numeric
  if (k && k.ndim() == 1 && k.shape(0) == 4) {
    f.fx = float(k.at(0)), f.fy = float(k.at(1)), f.cx = float(k.at(2)), f.cy = float(k.at(3));
  } else if (k && k.ndim() == 2 && k.shape(0) == 3 && k.shape(1) == 3) {
    f.fx = float(k.at(0, 0)), f.fy = float(k.at(1, 1)), f.cx = float(k.at(0, 2)), f.cy = float(k.at(1, 2));
  } else {
    throw Error("run: K must be (fx, fy, cx, cy) or a 3x3 matrix, got " + std::string(py::repr(obj)));
  }
}

void read_pose(const py::handle& obj, Frame& f) {
  if (obj.is_none()) return;
  py::array a = py::array::ensure(obj);
  if (!a || (!py::isinstance<py::array_t<double>>(a) && !py::isinstance<py::array_t<float>>(a)))
    throw Error("run: pose must be a float64 (4, 4) camera->world matrix or None");
  auto p = checked_array<double>(py::array_t<double, py::array::forcecast>::ensure(a), "run: pose", {4, 4});
  std::copy(p.data(), p.data() + 16, f.pose.begin());
  f.has_pose = true;
}

RunInputs check_inputs(const Model& model, py::handle rgb, py::handle depth, py::handle sparse_grid,
                       py::handle K, py::handle pose, py::handle points, double timestamp) {
  const py::ssize_t H = model.input_height(), W = model.input_width();
  RunInputs in;
  in.rgb = checked_array<uint8_t>(rgb, "run: rgb", {H, W, 3});
  if (depth.is_none() == sparse_grid.is_none())
    throw Error(std::string("run: give exactly one of depth=float32 (H, W) and sparse_grid=float32 ") +
                "(H/4, W/4) (got " + (depth.is_none() ? "neither" : "both") + ")");
  Frame& f = in.frame;
  f.width = int(W), f.height = int(H);
  f.rgb = in.rgb.data();
  if (!depth.is_none()) {
    in.depth = checked_array<float>(depth, "run: depth", {H, W});
    f.depth = in.depth.data();
  } else {
    in.sparse_grid = checked_array<float>(sparse_grid, "run: sparse_grid", {H / 4, W / 4});
    f.sparse_grid = in.sparse_grid.data();
  }
  read_K(K, f);
  read_pose(pose, f);
  if (!points.is_none()) {
    in.points = checked_array<float>(points, "run: points", {-1, 3 + model.point_feature_dim()});
    f.points = in.points.data();
    f.num_points = int(in.points.shape(0));
  }
  f.timestamp = timestamp;
  return in;
}

py::list people_list(std::vector<Person>& people) {
  py::list out;
  for (const Person& p : people) {
    std::vector<float> kp;
    for (const Keypoint& k : p.keypoints) kp.insert(kp.end(), {k.x, k.y, k.score});
    py::dict d;
    d["box"] = to_numpy(std::vector<float>{p.x1, p.y1, p.x2, p.y2}, {4});
    d["score"] = p.score;
    d["keypoints"] = to_numpy(std::move(kp), {17, 3});
    out.append(d);
  }
  return out;
}

py::dict box_arrays(const std::vector<Box3D>& boxes, const std::vector<std::string>& names) {
  const py::ssize_t n = py::ssize_t(boxes.size());
  std::vector<int32_t> label;
  std::vector<float> score, center, size, heading;
  std::vector<double> centroid, axes, lengths;
  py::list name;
  for (const Box3D& b : boxes) {
    label.push_back(b.label);
    name.append(b.label >= 0 && size_t(b.label) < names.size() ? names[b.label] : std::string("?"));
    score.push_back(b.score);
    center.insert(center.end(), b.center.begin(), b.center.end());
    size.insert(size.end(), b.size.begin(), b.size.end());
    heading.push_back(b.heading);
    centroid.insert(centroid.end(), b.centroid.begin(), b.centroid.end());
    axes.insert(axes.end(), b.axes.begin(), b.axes.end());
    lengths.insert(lengths.end(), b.lengths.begin(), b.lengths.end());
  }
  py::dict d;
  d["label"] = to_numpy(std::move(label), {n});
  d["name"] = name;
  d["score"] = to_numpy(std::move(score), {n});
  d["center"] = to_numpy(std::move(center), {n, 3});
  d["size"] = to_numpy(std::move(size), {n, 3});
  d["heading"] = to_numpy(std::move(heading), {n});
  d["centroid"] = to_numpy(std::move(centroid), {n, 3});
  d["axes"] = to_numpy(std::move(axes), {n, 3, 3});
  d["lengths"] = to_numpy(std::move(lengths), {n, 3});
  return d;
}

PyResult to_python(Result&& r, const Tasks& tasks, const Model& model) {
  PyResult out;
  out.tasks = tasks.str();
  out.width = r.width, out.height = r.height;
  const py::ssize_t H = r.height, W = r.width;
  if (!r.depth.empty()) out.depth = to_numpy(std::move(r.depth), {H, W});
  if (!r.labels.empty()) out.labels = to_numpy(std::move(r.labels), {H, W});
  if (has_task(tasks, "pose")) out.people = people_list(r.people);
  if (has_task(tasks, "det")) out.boxes = box_arrays(r.boxes, model.det_class_names());
  if (r.has_ego) out.ego = to_numpy(r.ego, {6});
  for (const StageTime& t : r.timings) {
    py::dict d;
    d["name"] = t.name, d["ms"] = t.ms, d["gflop"] = t.gflop, d["lane"] = t.lane;
    out.timings.append(d);
  }
  return out;
}

PyResult run(const PyModel& self, py::object frame, py::object rgb, py::object depth,
             py::object sparse_grid, py::object K, py::object pose, py::object points,
             double timestamp, py::object tasks_obj, py::object state_obj) {
  std::shared_ptr<const Model> model = self.get();
  if (!frame.is_none()) {
    if (!rgb.is_none() || !depth.is_none() || !sparse_grid.is_none() || !K.is_none() || !pose.is_none())
      throw Error("run: give either a Frame or rgb=/depth=/sparse_grid=/K=/pose=, not both");
    for (const char* name : {"rgb", "depth", "K", "pose"})
      if (!py::hasattr(frame, name))
        throw Error(std::string("run: frame must be a mmism.Frame (read_frame()); it has no '") + name + "'");
    rgb = frame.attr("rgb"), depth = frame.attr("depth"), K = frame.attr("K"), pose = frame.attr("pose");
    if (py::hasattr(frame, "timestamp")) timestamp = frame.attr("timestamp").cast<double>();
    if (depth.is_none()) {  // no LiDAR: an all-missing grid, as `mmism dump`
      const size_t cells = size_t(model->input_height() / 4) * (model->input_width() / 4);
      sparse_grid = to_numpy(std::vector<float>(cells, 0.f),
                             {model->input_height() / 4, model->input_width() / 4});
    }
  }
  const Tasks tasks = parse_tasks(tasks_obj, *model);
  RunInputs in = check_inputs(*model, rgb, depth, sparse_grid, K, pose, points, timestamp);

  std::unique_ptr<PyState> temporary;
  PyState* st = nullptr;
  if (state_obj.is_none()) {
    temporary = std::make_unique<PyState>();
    temporary->model = model;
    temporary->state = model->new_state();
    st = temporary.get();
  } else {
    try {
      st = state_obj.cast<PyState*>();
    } catch (const py::cast_error&) {
      throw Error("run: state must be a mmism.State (Model.new_state()), got " +
                  std::string(py::str(py::type::handle_of(state_obj).attr("__name__"))));
    }
    if (st->model.get() != model.get())
      throw Error("run: this State was made by another Model");
  }
  Result r;
  {
    PyState::Claim claim(*st);
    py::gil_scoped_release unlocked;
    r = model->run(in.frame, tasks, *st->state);
  }
  return to_python(std::move(r), tasks, *model);
}

py::array_t<float> state_tensor(PyState& s, const std::string& name) {
  std::vector<float> data;
  std::vector<int64_t> shape;
  {
    PyState::Claim claim(s);
    if (!s.state->tensor(name, data, shape))
      throw Error("State.tensor: '" + name + "' was not computed by the last run of this State "
                  "(see docs/interfaces.md for the names; each belongs to a task)");
  }
  return to_numpy(std::move(data), std::vector<py::ssize_t>(shape.begin(), shape.end()));
}

std::string result_repr(const PyResult& r) {
  std::string s = "<mmism.Result tasks=" + r.tasks + " " + std::to_string(r.width) + "x" +
                  std::to_string(r.height);
  if (!r.people.is_none()) s += " people=" + std::to_string(py::len(r.people));
  if (!r.boxes.is_none()) s += " boxes=" + std::to_string(py::len(r.boxes["score"]));
  return s + (r.ego.is_none() ? "" : " ego") + ">";
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<PyState>(m, "State", R"(Per-stream buffers of a Model and the previous frame for ego-motion.

Make one with Model.new_state() per thread or video stream; a State is not shared by
concurrent runs (that raises mmism.Error). It keeps its Model alive after Model.close().)")
      .def("tensor", &state_tensor, py::arg("name"),
           R"(Any stage tensor of the last run by its `mmism dump` name (docs/interfaces.md), e.g.
"head_depth.depth", "head_seg.labels", "input.sparse", "input.K", "input.pose", as a float32
numpy array (a copy). Index tensors ("*_inds", "head_seg.labels") are float32 here; `mmism dump`
writes them as int32. Raises mmism.Error if the last run did not compute it.)")
      .def("reset", [](PyState& s) { PyState::Claim c(s); s.state->reset(); },
           "Forgets the previous frame: the next run starts a new ego-motion sequence.")
      .def("copy_sequence", [](PyState& s) {
             PyState::Claim c(s);
             std::vector<float> features;
             s.state->copy_sequence_to(features);
             const auto n = py::ssize_t(features.size());
             return to_numpy(std::move(features), {n});
           },
           R"(What this State carries to the next frame (the last frame's ego-motion features), as a
float32 array (a copy; empty when there is none: no frame yet, reset, or weights without
ego-motion). Give it to another State of the same Model with set_sequence(), and that State
runs the video's next frame with ego-motion.)")
      .def("set_sequence", [](PyState& s, const py::handle& features) {
             auto a = checked_array<float>(features, "State.set_sequence: features", {-1});
             std::vector<float> v(a.data(), a.data() + a.size());
             PyState::Claim c(s);
             s.state->set_sequence(v);
           }, py::arg("features"),
           R"(Continues the sequence another State of this Model was in (copy_sequence()); an empty
array starts a new one (as reset()). Raises mmism.Error if the features do not fit this Model.)")
      .def("set_threads", [](PyState& s, int threads) {
             if (threads < 0) throw Error("State.set_threads: threads must be >= 0, got " + std::to_string(threads));
             PyState::Claim c(s);
             s.state->set_threads(threads);
           }, py::arg("threads"),
           "Threads for runs with this State (0 = the Model's threads).");

  py::class_<PyResult>(m, "Result", R"(What Model.run returns. Arrays are numpy, owned by the result (no copy).

  tasks     the tasks run, "depth,seg,..."
  depth     float32 (192, 256) metres (tasks depth or det), else None
  labels    uint8 (192, 256) ADE20K-150 class index (task seg), else None
  people    list of {"box": float32 (4,) x1 y1 x2 y2 in pixels, "score": float,
            "keypoints": float32 (17, 3) x, y, score} (task pose, score-sorted), else None
  boxes     dict of arrays over the n boxes (task det), else None:
            "label" int32 (n,), "name" list of str, "score" float32 (n,);
            upright frame: "center", "size" float32 (n, 3), "heading" float32 (n,);
            world frame (ARKitScenes annotation form): "centroid" float64 (n, 3),
            "axes" float64 (n, 3, 3) rows = box axes, "lengths" float64 (n, 3)
  ego       float64 (6,) axis-angle (3) and translation (3) of T_{t-1 -> t} (task ego, from
            the second frame of a State on), else None
  timings   list of {"name", "ms", "gflop", "lane"} per stage; lane 0 ran on the whole
            team, lanes 1 and 2 side by side on one thread each (their ms overlap))")
      .def_readonly("tasks", &PyResult::tasks)
      .def_readonly("width", &PyResult::width)
      .def_readonly("height", &PyResult::height)
      .def_readonly("depth", &PyResult::depth)
      .def_readonly("labels", &PyResult::labels)
      .def_readonly("people", &PyResult::people)
      .def_readonly("boxes", &PyResult::boxes)
      .def_readonly("ego", &PyResult::ego)
      .def_readonly("timings", &PyResult::timings)
      .def("__repr__", &result_repr);

  py::class_<PyModel>(m, "Model", R"(A loaded mmism weights file (.safetensors): immutable, shared by threads.

  m = mmism.Model("mmism.safetensors", threads=2)
  s = m.new_state()
  r = m.run(mmism.read_frame("scenes/41069025", "305.244"), tasks="depth,seg", state=s)

Raises mmism.Error naming the file if it is missing, truncated or not an mmism weights file.
close() (or a `with` block) releases the weights; States made from it keep them alive.)")
      .def(py::init<const std::string&, int>(), py::arg("path"), py::arg("threads") = 2,
           "Loads the weights file; threads = kernel threads per run (0 = all cores).")
      .def_property_readonly("tasks", [](const PyModel& s) { return task_tuple(s.get()->available_tasks()); },
                             "Tasks the weights file can run, e.g. ('depth', 'seg', 'pose', 'det', 'ego').")
      .def_property_readonly("seg_class_names", [](const PyModel& s) { return s.get()->seg_class_names(); },
                             "The 150 ADE20K class names, indexed by Result.labels.")
      .def_property_readonly("det_class_names", [](const PyModel& s) { return s.get()->det_class_names(); },
                             "The 3D box class names, indexed by Result.boxes['label'].")
      .def_property_readonly("config", [](const PyModel& s) {
             return py::module_::import("json").attr("loads")(s.get()->config_json());
           }, "The model config of the weights file as a dict.")
      .def_property_readonly("checksum", [](const PyModel& s) { return s.get()->checksum(); },
                             "FNV-1a 64 of the weights file, 16 hex digits.")
      .def_property_readonly("input_size", [](const PyModel& s) {
             return py::make_tuple(s.get()->input_width(), s.get()->input_height());
           }, "(width, height) of the model input: rgb is (height, width, 3).")
      .def_property_readonly("point_feature_dim", [](const PyModel& s) { return s.get()->point_feature_dim(); },
                             "d of the optional points= array's (N, 3 + d) rows.")
      .def_property_readonly("threads", [](const PyModel& s) { return s.get()->threads(); },
                             "Kernel threads per run (resolved).")
      .def_property_readonly("path", &PyModel::path, "The weights file.")
      .def_property_readonly("closed", &PyModel::closed, "True after close().")
      .def("new_state", [](const PyModel& s) {
             auto st = std::make_unique<PyState>();
             st->model = s.get();
             st->state = st->model->new_state();
             return st;
           }, "A new State: one per thread or video stream.")
      .def("run", &run, py::arg("frame") = py::none(), py::kw_only(), py::arg("rgb") = py::none(),
           py::arg("depth") = py::none(), py::arg("sparse_grid") = py::none(),
           py::arg("K") = py::none(), py::arg("pose") = py::none(), py::arg("points") = py::none(),
           py::arg("timestamp") = 0.0, py::arg("tasks") = py::none(), py::arg("state") = py::none(),
           R"(Runs the model on one frame, with the GIL released. Returns a mmism.Result.

Give a mmism.Frame (from read_frame) or the arrays:
  rgb          uint8 (H, W, 3) RGB at the model input size (Model.input_size, 256 x 192)
  depth        float32 (H, W) LiDAR depth in metres (0, NaN, <0 or > max depth = missing), or
  sparse_grid  float32 (H/4, W/4) the sparse-depth grid directly; exactly one of the two
  K            (fx, fy, cx, cy) of the H x W image, or a 3x3 intrinsics matrix
  pose         float64 (4, 4) camera->world, or None (det then assumes a level camera at the origin)
  points       float32 (N, 3 + d) points fed straight to the 3D branch (parity checks), or None
tasks: "depth,seg,pose,det,ego" (any subset, "all"), a list of names, or None = all the file has.
state: a State from new_state() (needed for ego across frames, and to read State.tensor);
None runs with a fresh one.
Arrays must have exactly these dtypes and shapes (mmism.Error otherwise, never a cast);
non-contiguous arrays are copied.)")
      .def("close", &PyModel::close, "Releases the weights; later calls raise mmism.Error.")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PyModel& s, py::args) { s.close(); })
      .def("__repr__", [](const PyModel& s) {
        return "<mmism.Model " + s.path() + (s.closed() ? " closed" : " tasks=" + s.get()->available_tasks().str()) + ">";
      });
}

}  // namespace mmism::py_binding
