// mmism.read_frame / mmism.list_frames: frames of an ARKitScenes-style scene folder, read by
// the same scene reader as the CLI (src/io/scene.h): decoding, resizing, K scaling, pose lookup.
#include "tools/python/src/frame.h"

#include <pybind11/stl.h>

#include <cmath>

#include "tools/python/src/arrays.h"
#include "tools/python/src/bindings.h"
#include "src/io/scene.h"

namespace mmism::py_binding {

namespace {

io::Scene one_scene(const std::string& dir) {
  auto scenes = io::find_scenes(dir);
  if (scenes.size() != 1)
    throw Error(dir + ": expected one scene folder, found " + std::to_string(scenes.size()) +
                " scenes");
  return scenes[0];
}

// The frame whose timestamp equals `ts` to the millisecond ("305.244", 305.244 or "305.2440").
const io::FrameRef& find_frame(const io::Scene& sc, const std::string& ts) {
  long long want = 0;
  if (!io::parse_timestamp_ms(ts, &want)) throw Error(sc.dir + ": bad timestamp '" + ts + "'");
  for (const auto& f : sc.frames) {
    long long ms = 0;
    if (io::parse_timestamp_ms(f.ts, &ms) && ms == want) return f;
  }
  throw Error(sc.dir + ": no frame with timestamp " + ts);
}

std::string ts_string(const py::handle& ts) {
  if (py::isinstance<py::str>(ts)) return ts.cast<std::string>();
  if (py::isinstance<py::float_>(ts) || py::isinstance<py::int_>(ts))
    return io::format_timestamp_ms(std::llround(ts.cast<double>() * 1000.0));
  throw Error("read_frame: ts must be a str such as \"305.244\" or a number of seconds");
}

PyFrame read_frame(const std::string& scene_dir, const py::handle& ts_obj, int width, int height) {
  if (width < 1 || height < 1)
    throw Error("read_frame: width and height must be positive, got " + std::to_string(width) +
                "x" + std::to_string(height));
  const std::string ts = ts_string(ts_obj);
  io::LoadedFrame f;
  {
    py::gil_scoped_release unlocked;  // image decoding and resizing
    const io::Scene sc = one_scene(scene_dir);
    const io::FrameRef& ref = find_frame(sc, ts);
    io::Trajectory traj;
    if (!sc.traj_path.empty()) traj = io::Trajectory::load(sc.traj_path);
    f = io::load_frame(sc, ref, traj, width, height);
  }
  const py::ssize_t H = f.height, W = f.width;
  PyFrame out;
  out.image_id = f.image_id;
  long long ms = 0;
  io::parse_timestamp_ms(ts, &ms);
  out.timestamp = double(ms) / 1000.0;
  out.rgb = to_numpy(std::move(f.rgb), {H, W, 3});
  if (!f.depth.empty()) out.depth = to_numpy(std::move(f.depth), {H, W});
  if (!f.confidence.empty()) out.confidence = to_numpy(std::move(f.confidence), {H, W});
  out.K = py::make_tuple(f.fx, f.fy, f.cx, f.cy);
  if (f.pose.valid) out.pose = to_numpy(f.pose.cam_to_world, {4, 4});
  return out;
}

std::vector<std::string> list_frames(const std::string& scene_dir) {
  const io::Scene sc = one_scene(scene_dir);
  std::vector<std::string> ts;
  for (const auto& f : sc.frames) ts.push_back(f.ts);
  return ts;
}

}  // namespace

void bind_frame(py::module_& m) {
  py::class_<PyFrame>(m, "Frame", R"(One input frame as numpy arrays: what read_frame returns and Model.run takes.

Attributes (all writable):
  image_id    "<video_id>_<ts>"
  timestamp   seconds
  rgb         uint8 (H, W, 3), RGB order
  depth       float32 (H, W) LiDAR depth in metres (0 = missing), or None when the scene has none
              (Model.run then uses an all-missing sparse grid, as `mmism dump` does)
  confidence  uint8 (H, W) ARKit confidence, or None
  K           (fx, fy, cx, cy) of the H x W image
  pose        float64 (4, 4) camera->world, or None when the trajectory has no pose for it)")
      .def(py::init<>())
      .def_readwrite("image_id", &PyFrame::image_id)
      .def_readwrite("timestamp", &PyFrame::timestamp)
      .def_readwrite("rgb", &PyFrame::rgb)
      .def_readwrite("depth", &PyFrame::depth)
      .def_readwrite("confidence", &PyFrame::confidence)
      .def_readwrite("K", &PyFrame::K)
      .def_readwrite("pose", &PyFrame::pose)
      .def("__repr__", [](const PyFrame& f) {
        return "<mmism.Frame " + f.image_id + " K=" + std::string(py::repr(f.K)) +
               (f.depth.is_none() ? " no depth" : "") + (f.pose.is_none() ? " no pose" : "") + ">";
      });

  m.def("read_frame", &read_frame, py::arg("scene_dir"), py::arg("ts"), py::arg("width") = 256,
        py::arg("height") = 192,
        R"(Reads one frame of an ARKitScenes-style scene folder exactly as `mmism run` / `mmism dump`
do (both layouts, .pincam lookup, .traj pose, 16-bit depth in mm), resized to width x height
(the model input, 256 x 192 by default) with K scaled to match. ts is the timestamp of the file
names ("305.244") or a number of seconds. Returns a mmism.Frame. Raises mmism.Error naming the
file for a missing or corrupt frame.)");
  m.def("list_frames", &list_frames, py::arg("scene_dir"),
        "Timestamps (str, sorted by time) of the frames of one scene folder, for read_frame.");
}

}  // namespace mmism::py_binding
