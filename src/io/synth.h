// Synthetic ARKitScenes-style scenes (3DOD layout, docs/data.md) for tests and the demo:
// a room with furniture boxes of the 17 classes and a standing person, ray cast at 256x192 into
// RGB, LiDAR-like depth, confidence, ADE20K-150 teacher labels, with .pincam, .traj and the
// 3DOD annotation. Deterministic per seed on every platform (mt19937 with hand-written
// distributions). No OpenCV types in this header.
#pragma once
#include <string>
#include <vector>

namespace mmism::io {

struct SynthOptions {
  int scenes = 2;
  int frames = 10;
  unsigned seed = 0;
  long long first_video_id = 41000001;  // scene k gets first_video_id + k
};

struct SynthScene {
  std::string video_id;
  std::string dir;  // <out>/<video_id>
  int frames = 0;
  int boxes = 0;    // annotated objects
};

// Writes the scenes under `out_dir` (created if needed; same-named files are replaced, others
// left alone). Layout per scene:
//   <id>/<id>_3dod_annotation.json
//   <id>/<id>_frames/lowres_wide/<id>_<ts>.png             RGB 8-bit 256x192
//   <id>/<id>_frames/lowres_depth/<id>_<ts>.png            uint16 mm, 0 = invalid
//   <id>/<id>_frames/confidence/<id>_<ts>.png              uint8 0..2
//   <id>/<id>_frames/lowres_wide_intrinsics/<id>_<ts>.pincam
//   <id>/<id>_frames/lowres_wide.traj                      world->camera angle-axis, 10 Hz
//   <id>/<id>_frames/seg_teacher/<id>_<ts>.png             uint8 ADE20K-150 class index
// Timestamps 1000.000, 1000.100, ... Throws std::runtime_error naming the file on I/O errors.
std::vector<SynthScene> write_synthetic_scenes(const std::string& out_dir, const SynthOptions& opt);

// Atomic writes (temp file in the same folder + rename). PNG: `channels` 1 or 3 (RGB order for
// 3), `bits` 8 or 16, rows packed. Throw std::runtime_error naming the file.
void write_png_atomic(const std::string& path, int width, int height, int channels, int bits,
                      const void* data);
void write_text_atomic(const std::string& path, const std::string& text);

// ADE20K-150 index (SceneParsing objectInfo150 order, 0-based) used for an ARKitScenes class in
// the teacher labels; -1 for an unknown name. Also the fixed indices of the room surfaces.
int ade20k_index_of_det_class(const std::string& label);
constexpr int kAdeWall = 0, kAdeFloor = 3, kAdeCeiling = 5, kAdePerson = 12;

}  // namespace mmism::io
