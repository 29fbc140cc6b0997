// Reading ARKitScenes frames from disk into mmism::Frame (target mmism::io; docs/data.md has
// the folder layout). Only standard headers: OpenCV, which decodes the images, stays inside.
//
//   mmism::ArkitScene scene("ARKitScenes/3dod/Validation/41069025");
//   mmism::FrameData f = scene.read_frame(0);               // resized to 256x192, K scaled
//   model->run(f.frame, mmism::Tasks::all(), *state, result);
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <mmism/mmism.h>

namespace mmism {

// One frame read from disk: `frame` points into the buffers next to it, so keep this object
// alive (moving it is fine, copying is not allowed) while the frame is in use.
struct MMISM_API FrameData {
  std::string image_id;         // "<video_id>_<timestamp>"
  std::string timestamp;        // as in the file names, e.g. "305.244"
  std::vector<uint8_t> rgb;     // height x width x 3
  std::vector<float> depth;     // metres, height x width; empty when the frame has no depth file
  std::vector<float> sparse_grid;  // all-missing 48x64 grid, used when depth is empty
  Frame frame;                  // has_pose is false when the scene has no (matching) .traj line

  FrameData() = default;
  FrameData(FrameData&&) = default;
  FrameData& operator=(FrameData&&) = default;
  FrameData(const FrameData&) = delete;
  FrameData& operator=(const FrameData&) = delete;
};

// One ARKitScenes scene folder, either layout (3DOD `<id>/<id>_frames/...` or raw `<id>/...`):
// its frames (from the RGB files, sorted by time) and its trajectory, read once.
class MMISM_API ArkitScene {
 public:
  // Throws mmism::Error naming the folder when it is not exactly one readable scene.
  explicit ArkitScene(const std::string& scene_dir);
  ~ArkitScene();
  ArkitScene(ArkitScene&&) noexcept;
  ArkitScene& operator=(ArkitScene&&) noexcept;

  const std::string& video_id() const;
  const std::vector<std::string>& timestamps() const;  // of every frame, sorted by time

  // RGB, depth (16-bit mm PNG -> metres), the .pincam intrinsics and the .traj pose of frame
  // `index`, resized to width x height with K scaled. Throws mmism::Error naming the file and
  // the problem (missing, undecodable, wrong bit depth, bad .traj line, ...).
  FrameData read_frame(size_t index, int width = 256, int height = 192) const;
  // The same for the frame whose timestamp is `timestamp` ("305.244").
  FrameData read_frame(const std::string& timestamp, int width = 256, int height = 192) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmism
