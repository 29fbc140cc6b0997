// mmism/frame_io.h over the scene reader of src/io/scene.h: its errors become mmism::Error,
// its LoadedFrame becomes a FrameData whose Frame points into the FrameData's own buffers.
#include <mmism/frame_io.h>

#include <utility>

#include "src/io/loaded_frame.h"
#include "src/io/scene.h"

namespace mmism {

Frame io::as_model_frame(const LoadedFrame& f, std::vector<float>& empty_grid) {
  Frame fr;
  fr.rgb = f.rgb.data();
  fr.width = f.width;
  fr.height = f.height;
  if (!f.depth.empty()) {
    fr.depth = f.depth.data();
  } else {
    empty_grid.assign(size_t(f.height / 4) * size_t(f.width / 4), 0.f);
    fr.sparse_grid = empty_grid.data();
  }
  fr.fx = f.fx;
  fr.fy = f.fy;
  fr.cx = f.cx;
  fr.cy = f.cy;
  fr.has_pose = f.pose.valid;
  fr.pose = f.pose.cam_to_world;
  return fr;
}

struct ArkitScene::Impl {
  io::Scene scene;
  io::Trajectory traj;
  std::vector<std::string> timestamps;
};

namespace {

// Runs `body`, turning the reader's exceptions into mmism::Error (their messages name the file).
template <class F>
auto reading(F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const io::FrameError& e) {
    throw Error(e.what());
  } catch (const io::SceneError& e) {
    throw Error(e.what());
  }
}

FrameData to_frame_data(const io::FrameRef& ref, io::LoadedFrame&& f) {
  FrameData d;
  d.image_id = std::move(f.image_id);
  d.timestamp = ref.ts;
  d.frame = io::as_model_frame(f, d.sparse_grid);
  d.frame.timestamp = ref.time;
  d.rgb = std::move(f.rgb);  // the buffers move, so the frame's pointers stay valid
  d.depth = std::move(f.depth);
  return d;
}

}  // namespace

ArkitScene::ArkitScene(const std::string& scene_dir) : impl_(std::make_unique<Impl>()) {
  reading([&] {
    std::vector<io::Scene> found = io::find_scenes(scene_dir);
    if (found.size() != 1)
      throw Error(scene_dir + ": expected one scene folder, found " + std::to_string(found.size()) +
                  " scenes (give the folder of one scene)");
    impl_->scene = std::move(found.front());
    if (!impl_->scene.traj_path.empty()) impl_->traj = io::Trajectory::load(impl_->scene.traj_path);
  });
  for (const io::FrameRef& f : impl_->scene.frames) impl_->timestamps.push_back(f.ts);
}

ArkitScene::~ArkitScene() = default;
ArkitScene::ArkitScene(ArkitScene&&) noexcept = default;
ArkitScene& ArkitScene::operator=(ArkitScene&&) noexcept = default;

const std::string& ArkitScene::video_id() const { return impl_->scene.video_id; }
const std::vector<std::string>& ArkitScene::timestamps() const { return impl_->timestamps; }

FrameData ArkitScene::read_frame(size_t index, int width, int height) const {
  const io::Scene& scene = impl_->scene;
  if (index >= scene.frames.size())
    throw Error(scene.dir + ": frame index " + std::to_string(index) + " out of range (" +
                std::to_string(scene.frames.size()) + " frames)");
  if (width <= 0 || height <= 0 || width % 4 != 0 || height % 4 != 0)
    throw Error("read_frame: size " + std::to_string(width) + "x" + std::to_string(height) +
                " is not a positive multiple of 4");
  const io::FrameRef& ref = scene.frames[index];
  return reading([&] { return to_frame_data(ref, io::load_frame(scene, ref, impl_->traj, width, height)); });
}

FrameData ArkitScene::read_frame(const std::string& timestamp, int width, int height) const {
  long long want = 0, have = 0;
  if (!io::parse_timestamp_ms(timestamp, &want))
    throw Error(impl_->scene.dir + ": '" + timestamp + "' is not a frame timestamp");
  const auto& frames = impl_->scene.frames;
  for (size_t i = 0; i < frames.size(); ++i)
    if (io::parse_timestamp_ms(frames[i].ts, &have) && have == want) return read_frame(i, width, height);
  throw Error(impl_->scene.dir + ": no frame with timestamp " + timestamp);
}

}  // namespace mmism
