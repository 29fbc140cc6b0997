// ARKitScenes-style scene reading (docs/data.md): both layouts (3DOD `<id>/<id>_frames/...`
// and raw `<id>/...`), frame list from the RGB files, .pincam lookup (ts, ts-0.001, ts+0.001),
// .traj inverted to camera->world and matched by timestamp, 16-bit depth in mm, optional
// confidence, the 3DOD annotation JSON. No OpenCV types in this header.
#pragma once
#include <array>
#include <cstdint>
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
//
// Bad lines do not spoil the whole trajectory: load() keeps every good line and remembers the
// bad ones; lookup() throws FrameError ("<file>:<line>: ...") only for a frame whose pose could
// have come from a bad line (its ts matches the bad line's ts within 0.005 s, or the bad line's
// ts is unreadable and no good line matches). Every other frame of the scene still gets its pose.
// load() itself throws FrameError only when the file cannot be read at all.
//
// Matching (docs/data.md, tenFpsDataLoader.py): the line whose ts rounds to the frame's ts in
// milliseconds wins; else, if good lines lie on both sides within 0.005 s, the pose is
// interpolated between those two neighbours (rotation slerp, camera-centre lerp, in
// camera->world form); else the single neighbour within 0.005 s; else no pose (valid = false).
class Trajectory {
 public:
  static Trajectory load(const std::string& path);
  // The same from the file's text (`path` names it in messages); load() = read + parse.
  static Trajectory parse(const std::string& text, const std::string& path);
  // Line whose ts rounds (3 decimals) to `time`, else nearest within 0.005 s (interpolated).
  Pose lookup(double time) const;
  bool empty() const { return times_.empty(); }

  struct BadLine {
    int line = 0;           // 1-based
    bool has_time = false;  // ts itself readable
    double time = 0;
    std::string reason;
  };
  const std::vector<BadLine>& bad_lines() const { return bad_; }
  const std::string& path() const { return path_; }
  size_t size() const { return times_.size(); }

 private:
  std::vector<double> times_;                    // sorted ascending
  std::vector<std::array<double, 16>> poses_;    // camera->world, row-major
  std::vector<BadLine> bad_;
  std::string path_;
};

struct LoadedFrame {
  std::string image_id;  // "<video_id>_<ts>"
  int width = 0, height = 0;            // after resizing to the requested size
  std::vector<uint8_t> rgb;             // height x width x 3, RGB
  std::vector<float> depth;             // metres (0 = invalid), height x width; empty if absent
  std::vector<uint8_t> confidence;      // empty if absent
  float fx = 0, fy = 0, cx = 0, cy = 0; // scaled to width x height
  Pose pose;
  bool pose_missing = false;  // the scene has a trajectory but no pose for this frame (allowed)
};

// Reads one frame and resizes to width x height (bilinear; INTER_AREA when shrinking; depth
// nearest), scaling K. Throws FrameError naming the file and the problem. `traj` may be empty.
// Details (helper G1): RGB must be 8-bit with 3 channels (an alpha channel is dropped), returned
// in RGB order; depth must be a 16-bit single-channel PNG (else "wrong bit depth"), metres =
// value/1000, absent file -> depth empty; confidence (8-bit) optional. K refers to the
// .pincam's own width x height and is scaled so pixel centres map onto pixel centres:
// fx' = fx·sx, cx' = (cx + 0.5)·sx − 0.5 (sx = width / pincam width; same for y). Nearest
// resizing of depth/confidence takes source pixel floor((x + 0.5)·src/dst). The pose comes from
// traj.lookup(f.time), which may throw FrameError for a bad .traj line (see Trajectory). A frame
// with no pose in a non-empty trajectory throws FrameError, unless allow_missing_pose: then it
// has no pose (camera coordinates) and pose_missing is set.
// Files that exist but cannot be read (symlink loop, permission, a folder) are errors, never
// taken as absent; images are refused above max_image_pixels() from their header.
// read_confidence false: confidence/ is not looked at (`mmism run`: the model takes none, and
// decoding it was a tenth of the frame's reading time); `confidence` stays empty.
LoadedFrame load_frame(const Scene& scene, const FrameRef& f, const Trajectory& traj, int width,
                       int height, bool allow_missing_pose = false, bool read_confidence = true);

struct GtBox {
  std::string label;  // normalised (" ", "-", "/" -> "_")
  std::array<double, 3> centroid{}, lengths{};
  std::array<double, 9> axes{};  // rows = box axes in world
};
// Empty or missing "data" = no boxes. Throws SceneError on malformed JSON.
// An empty path (Scene::annotation_path of a scene without the file) also gives no boxes.
// Labels are kept even when outside the 17 classes (evaluation ignores those).
std::vector<GtBox> read_annotation(const std::string& path);

// ---- additions (helper G1) ------------------------------------------------------------------

// A prediction box file (`boxes/<id>_<ts>.json` of `mmism run`): the annotation schema plus
// "score" per box, which is required here. Throws FrameError naming the file (and box index).
std::vector<GtBox> read_boxes_json(const std::string& path, std::vector<float>* scores);
// The parsers of read_annotation / read_boxes_json on text already read (`path` for messages).
std::vector<GtBox> parse_annotation_text(const std::string& text, const std::string& path);
std::vector<GtBox> parse_boxes_text(const std::string& text, const std::string& path,
                                    std::vector<float>* scores);

// "<label>" normalised: " ", "-", "/" -> "_".
std::string normalize_label(const std::string& label);

// Frame timestamps as integer milliseconds: "305.244" -> 305244 (rounded to 3 decimals, no
// float parsing trouble), and back: 305244 -> "305.244". parse returns false on non-numbers.
bool parse_timestamp_ms(const std::string& ts, long long* ms);
std::string format_timestamp_ms(long long ms);

// <frames_dir>/<subdir>/<video_id>_<ts><ext>, e.g. frame_path(s, f, "lowres_depth", ".png").
std::string frame_path(const Scene& scene, const FrameRef& f, const std::string& subdir,
                       const std::string& ext);

struct Intrinsics {
  int width = 0, height = 0;  // the image size K refers to (first two numbers of the .pincam)
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::string path;           // the .pincam actually used
};
// lowres_wide_intrinsics/<id>_<ts>.pincam, else ts-0.001, else ts+0.001. Throws FrameError.
Intrinsics read_pincam(const Scene& scene, const FrameRef& f);
Intrinsics parse_pincam_file(const std::string& path);  // throws FrameError naming the file
Intrinsics parse_pincam_text(const std::string& text, const std::string& path);

// Images are refused from their PNG/JPEG header, before decoding, when width x height exceeds
// this cap (default a few times the 1920x1440 of ARKit's wide camera); <= 0 restores the default.
constexpr long long kDefaultMaxImagePixels = 4LL * 1920 * 1440;
void set_max_image_pixels(long long pixels);
long long max_image_pixels();
// Decodes the image file at `path` (an output checked by `mmism run --resume`): throws
// FrameError naming it when unreadable, corrupt or (width, height > 0) of another size.
void check_image_file(const std::string& path, int width, int height);

// A 16-bit single-channel PNG (depth in mm, the lowres_depth encoding) at its own size.
// Throws FrameError naming the file ("missing", "cannot decode", "wrong bit depth").
struct DepthMM { int width = 0, height = 0; std::vector<uint16_t> mm; };
DepthMM read_depth_png_mm(const std::string& path);
// An 8-bit single-channel PNG (labels, confidence). Throws FrameError naming the file.
struct Gray8 { int width = 0, height = 0; std::vector<uint8_t> data; };
Gray8 read_gray8_png(const std::string& path);

}  // namespace mmism::io
