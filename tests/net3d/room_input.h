// A case of tests/net3d/make_goldens.py (by default "room") as a Det3DInput: weights, config
// and the frame (depth, RGB, K, pose, seg softmax), for the tests and the benchmark that run
// the whole 3D branch.
#pragma once
#include <cstring>
#include <string>
#include <vector>

#include "src/model/detector3d.h"
#include "src/runtime/npy.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {
namespace test {

struct RoomInput {
  std::string dir;  // ends with '/'
  WeightsFile weights;
  Config cfg;
  std::vector<float> depth, K, seg;
  NpyArray rgb, pose;

  explicit RoomInput(const std::string& case_dir)
      : dir(case_dir), weights(WeightsFile::open(dir + "weights.safetensors")),
        cfg(parse_config(weights.config_json(), weights.source())),
        depth(read_npy(dir + "in.depth.npy").to_float()), K(read_npy(dir + "in.K.npy").to_float()),
        seg(read_npy(dir + "in.seg_prob.npy").to_float()), rgb(read_npy(dir + "in.rgb.npy")),
        pose(read_npy(dir + "in.pose.npy")) {}
#ifdef MMISM_GOLDEN_DIR
  RoomInput() : RoomInput(std::string(MMISM_GOLDEN_DIR) + "/net3d_golden/room/") {}
#endif

  Det3DInput input() const {
    Det3DInput in;
    in.depth = ConstCHW(depth.data(), 1, 192, 256);
    in.rgb = reinterpret_cast<const uint8_t*>(rgb.bytes.data());
    in.fx = K[0], in.fy = K[1], in.cx = K[2], in.cy = K[3];
    in.has_pose = true;
    std::memcpy(in.pose.data(), pose.bytes.data(), 16 * sizeof(double));
    in.seg_prob = ConstCHW(seg.data(), 150, 48, 64);
    return in;
  }
};

}  // namespace test
}  // namespace mmism
