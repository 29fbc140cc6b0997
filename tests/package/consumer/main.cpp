// An app on the installed mmism: find_package(mmism), mmism::mmism + mmism::io, nothing else.
#include <mmism/frame_io.h>
#include <mmism/mmism.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc < 3) return std::fprintf(stderr, "usage: consumer WEIGHTS SCENE_DIR\n"), 2;
  try {
    auto model = mmism::Model::load(argv[1]);  // immutable; share it between threads
    auto state = model->new_state();           // one per stream
    mmism::ArkitScene scene(argv[2]);
    mmism::Result result;  // reused: no allocation after the first frame
    for (size_t i = 0; i < scene.timestamps().size(); ++i) {
      mmism::FrameData frame = scene.read_frame(i);  // 256x192, K scaled, pose from the .traj
      model->run(frame.frame, mmism::Task::Depth | mmism::Task::Det, *state, result);
      std::printf("%s: %zu boxes, depth at the centre %.2f m\n", frame.image_id.c_str(),
                  result.boxes.size(), result.depth[96 * 256 + 128]);
    }
    std::printf("mmism %s, tasks %s\n", mmism::version(), model->available_tasks().str().c_str());
  } catch (const mmism::Error& e) {
    return std::fprintf(stderr, "%s\n", e.what()), 1;
  }
}
