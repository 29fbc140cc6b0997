// Output writers of `mmism run` (docs/interfaces.md "Outputs"). Every file is written atomically:
// into a temporary file beside the target, then renamed over it, so a reader (or --resume)
// never sees half a file. Each writer throws std::runtime_error naming the path on failure.
// No OpenCV/PCL types in this header.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <mmism/mmism.h>

namespace mmism::io {

// OpenCV's own worker pool (TBB on Debian) for decoding, resizing and drawing: 1 keeps its
// idle-spinning workers from competing with the model's OpenMP threads (`mmism run` does
// this; these images are small, the pool buys nothing).
void set_image_threads(int threads);

// How far a write goes before it returns. Both are atomic (a temp file renamed over the target:
// no reader, and no killed process, ever leaves half a file). Fsync also survives a power cut.
// RenameOnly leaves the flush to the file system: it saves two fsyncs per file (about 0.7 ms of
// CPU and 1.4 ms of waiting on ext4). `mmism run` uses it for the per-frame outputs, because
// its --resume re-checks every file of a frame and redoes a frame whose file a power cut lost.
enum class Durability { Fsync, RenameOnly };

// Writes `bytes` to `path` via `<dir>/.<name>.tmp<pid>` + rename (with Fsync: the temp file is
// fsynced before the rename and the folder after it). Fault injection for tests:
// MMISM_FAULT=abort_after_temp_write[:<path part>] aborts between the temp write and the
// rename; MMISM_FAULT=fail_write[:<path part>] fails as ENOSPC.
void write_file_atomic(const std::string& path, const std::string& bytes,
                       Durability durability = Durability::Fsync);
std::string temp_path_for(const std::string& path);  // the temp file write_file_atomic uses
bool is_temp_name(const std::string& name);  // ".<name>.tmp<digits>", a file name without folder
// Creates the directory and its parents; throws naming it.
void make_dirs(const std::string& dir);
bool file_exists(const std::string& path);

// 16-bit PNG, millimetres (round to nearest, clamped to 65535); 0 for NaN / non-positive —
// the encoding of ARKitScenes `lowres_depth`.
void write_depth_png(const std::string& path, const float* metres, int width, int height,
                     Durability durability = Durability::Fsync);
// 8-bit single-channel PNG of class indices.
void write_labels_png(const std::string& path, const uint8_t* labels, int width, int height,
                      Durability durability = Durability::Fsync);

// COCO keypoint results: [{"image_id", "category_id": 1, "bbox": [x, y, w, h],
// "keypoints": [x, y, score] x 17, "score"}, ...].
struct PoseRecord {
  std::string image_id;
  Person person;
};
std::string poses_json(const std::vector<PoseRecord>& records);
void write_poses_json(const std::string& path, const std::vector<PoseRecord>& records);

// The `<video_id>_3dod_annotation.json` schema in world coordinates, plus "score" per box:
// {"image_id": ..., "data": [{"uid", "label", "score", "segments": {"obbAligned":
//   {"centroid", "axesLengths", "normalizedAxes"}}}]}.
std::string boxes_json(const std::vector<Box3D>& boxes, const std::vector<std::string>& class_names,
                       const std::string& image_id);
void write_boxes_json(const std::string& path, const std::vector<Box3D>& boxes,
                      const std::vector<std::string>& class_names, const std::string& image_id,
                      Durability durability = Durability::Fsync);

// One `.traj` line: "ts rx ry rz tx ty tz", angle-axis and translation of world->camera.
struct TrajEntry {
  std::string ts;                      // the frame's timestamp text, e.g. "305.244"
  std::array<double, 16> world_to_cam;  // row-major 4x4
};
std::string traj_text(const std::vector<TrajEntry>& entries);
void write_traj(const std::string& path, const std::vector<TrajEntry>& entries);

// Binary little-endian PLY of coloured points (x y z float, red green blue uchar), via PCL
// when the build has it.
void write_points_ply(const std::string& path, const std::vector<float>& xyz,
                      const std::vector<uint8_t>& rgb);

// Back-projects a depth map (metres, width x height; pixels with min_depth < d < max_depth,
// every `step`-th pixel in both directions) into camera coordinates (x right, y down, z
// forward), or world coordinates when cam_to_world is given. Colours from rgb (interleaved).
void cloud_from_depth(const float* depth, const uint8_t* rgb, int width, int height, float fx,
                      float fy, float cx, float cy, const std::array<double, 16>* cam_to_world,
                      float min_depth, float max_depth, int step, std::vector<float>& xyz,
                      std::vector<uint8_t>& colours);

// 4x4 row-major helpers for the writers and the CLI.
std::array<double, 16> invert_rigid(const std::array<double, 16>& T);
std::array<double, 16> multiply(const std::array<double, 16>& A, const std::array<double, 16>& B);
// Rigid transform from angle-axis (3) and translation (3): x' = R x + t.
std::array<double, 16> rigid_from_axis_angle(const std::array<double, 6>& aa_t);

}  // namespace mmism::io
