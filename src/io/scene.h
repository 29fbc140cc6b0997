// ARKitScenes-style scene reading (ARKITSCENES.md): both layouts (3DOD `<id>/<id>_frames/...`
// and raw `<id>/...`), frame list from the RGB files, .pincam lookup (ts, ts-0.001, ts+0.001),
// .traj inverted to camera->world and matched by timestamp, 16-bit depth in mm, optional
// confidence, the 3DOD annotation JSON. No OpenCV types in this header.
#pragma once
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace mmism::io {

// A problem with one frame (missing/corrupt file, ...): the message names the file.
class FrameError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// An unusable scene or root folder.
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct FrameRef {
  std::string ts;       // as in the file name, e.g. "305.244"
  double time = 0;      // seconds
  std::string rgb_path;
};

struct Scene {
  std::string video_id;
  std::string dir;         // <root>/<video_id>
  std::string frames_dir;  // dir/<id>_frames (3DOD) or dir (raw)
  std::vector<FrameRef> frames;  // sorted by time
  std::string annotation_path;   // "" if absent
  std::string traj_path;         // "" if absent
};

// One scene folder or a folder of scene folders; scenes sorted by video id. Throws SceneError.
std::vector<Scene> find_scenes(const std::string& scene_or_root);

struct Pose { bool valid = false; std::array<double, 16> cam_to_world{}; };
// Parses a .traj (ts rx ry rz tx ty tz, world->camera angle-axis) into camera->world poses.
// Bad lines (wrong count, NaN) throw FrameError naming file and line.
class Trajectory {
 public:
  static Trajectory load(const std::string& path);
  // Line whose ts rounds (3 decimals) to `time`, else nearest within 0.005 s (interpolated).
  Pose lookup(double time) const;
  bool empty() const { return times_.empty(); }
 private:
  std::vector<double> times_;
  std::vector<std::array<double, 16>> poses_;
};

struct LoadedFrame {
  std::string image_id;  // "<video_id>_<ts>"
  int width = 0, height = 0;            // after resizing to the requested size
  std::vector<uint8_t> rgb;             // height x width x 3, RGB
  std::vector<float> depth;             // metres (0 = invalid), height x width; empty if absent
  std::vector<uint8_t> confidence;      // empty if absent
  float fx = 0, fy = 0, cx = 0, cy = 0; // scaled to width x height
  Pose pose;
};

// Reads one frame and resizes to width x height (bilinear; INTER_AREA when shrinking; depth
// nearest), scaling K. Throws FrameError naming the file and the problem. `traj` may be empty.
LoadedFrame load_frame(const Scene& scene, const FrameRef& f, const Trajectory& traj, int width,
                       int height);

struct GtBox {
  std::string label;  // normalised (" ", "-", "/" -> "_")
  std::array<double, 3> centroid{}, lengths{};
  std::array<double, 9> axes{};  // rows = box axes in world
};
// Empty or missing "data" = no boxes. Throws SceneError on malformed JSON.
std::vector<GtBox> read_annotation(const std::string& path);

}  // namespace mmism::io
