// run() of the 3D branch allocates nothing once the state is planned: every malloc-family call
// on every thread is counted around a second run (tests/common/alloc_counter).
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "tests/common/alloc_counter.h"

#include "src/model/detector3d.h"
#include "src/runtime/npy.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace {

std::string dir() { return std::string(MMISM_GOLDEN_DIR) + "/net3d_golden/room/"; }

TEST(Det3dRun, AllocatesNothingAfterPlanning) {
  WeightsFile w = WeightsFile::open(dir() + "weights.safetensors");
  const Config cfg = parse_config(w.config_json(), w.source());
  Detector3D det(w, cfg);
  auto state = det.make_state(2);
  const std::vector<float> depth = read_npy(dir() + "in.depth.npy").to_float();
  const std::vector<float> K = read_npy(dir() + "in.K.npy").to_float();
  const std::vector<float> seg = read_npy(dir() + "in.seg_prob.npy").to_float();
  const NpyArray rgb = read_npy(dir() + "in.rgb.npy");
  const NpyArray pose = read_npy(dir() + "in.pose.npy");
  Det3DInput in;
  in.depth = ConstCHW(depth.data(), 1, 192, 256);
  in.rgb = reinterpret_cast<const uint8_t*>(rgb.bytes.data());
  in.fx = K[0], in.fy = K[1], in.cx = K[2], in.cy = K[3];
  in.has_pose = true;
  std::memcpy(in.pose.data(), pose.bytes.data(), 16 * sizeof(double));
  in.seg_prob = ConstCHW(seg.data(), 150, 48, 64);
  std::vector<StageTime> times;
  times.reserve(256);
  for (int threads : {1, 2}) {
    det.run(in, *state, threads, &times);  // warm-up (thread teams)
    for (bool with_times : {false, true}) {
      times.clear();
      test::alloc_count_start();
      det.run(in, *state, threads, with_times ? &times : nullptr);
      EXPECT_EQ(test::alloc_count_stop(), 0) << threads << " threads, timings " << with_times;
    }
  }
  EXPECT_FALSE(Detector3D::boxes(*state).empty());
}

}  // namespace
}  // namespace mmism
