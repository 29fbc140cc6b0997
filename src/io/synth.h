// Synthetic ARKitScenes-style scenes (3DOD layout, docs/data.md) for tests, training and the
// demo: a room of random size, surfaces and lighting with 6-8 multi-part objects of the 17
// classes (synth_furniture.cpp) and 0-3 articulated people in varied poses (synth_people.cpp),
// seen along a camera path (pan, dolly or slide) and ray cast at 256x192 (synth_render.cpp)
// into RGB, exact and LiDAR-like depth, confidence and ADE20K-150 teacher labels, with .pincam,
// .traj, the 3DOD annotation and COCO person keypoints. Deterministic per seed on every
// platform (mt19937 with hand-written distributions). No OpenCV types in this header.
#pragma once
#include <string>
#include <vector>

namespace mmism::io {

struct SynthOptions {
  int scenes = 2;
  int frames = 10;
  unsigned seed = 0;
  long long first_video_id = 41000001;  // scene k gets first_video_id + k
  int min_people = 0, max_people = 3;     // people per room, 0..3
  bool mesh = false;                      // also write <id>/<id>_3dod_mesh.ply
};

struct SynthScene {
  std::string video_id;
  std::string dir;  // <out>/<video_id>
  int frames = 0;
  int boxes = 0;    // annotated objects
  int people = 0;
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
//                                 (people 12 = person, furniture parts their object's class)
//   <id>/<id>_frames/gt_depth/<id>_<ts>.png                uint16 mm, exact ray-cast depth
//   <id>/<id>_frames/person_keypoints.json                 COCO person keypoints: images =
//        the frames (id 1.. in time order, file_name "lowres_wide/<id>_<ts>.png"), annotations
//        with keypoints [x, y, v] x 17 (v 0 outside the image, 1 occluded, 2 visible), bbox,
//        area, num_keypoints; categories = COCO's person with its keypoint names and skeleton
//   <id>/<id>_3dod_mesh.ply (with `mesh`)                 the room as a coloured triangle mesh
// The annotation has ARKitScenes' key set (data, stats, comment, confirm, skipped; per box uid,
// label, modelId, children, objectId, hierarchy, isInGroup, labelType, attributes, segments).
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
