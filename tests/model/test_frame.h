// A deterministic room-like 256x192 frame for the public-API tests (tests/model).
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include <mmism/mmism.h>

namespace mmism::test {

struct TestFrame {
  std::vector<uint8_t> rgb;
  std::vector<float> depth;
  Frame frame;
};

// A deterministic room-like frame; `variant` shifts the texture and the camera.
inline TestFrame make_frame(int variant) {
  const int W = 256, H = 192;
  TestFrame t;
  t.rgb.resize(W * H * 3);
  t.depth.resize(W * H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      int i = v * W + u;
      t.rgb[3 * i + 0] = uint8_t((u * 3 + variant * 17) % 256);
      t.rgb[3 * i + 1] = uint8_t((v * 5 + u / 7) % 256);
      t.rgb[3 * i + 2] = uint8_t(128 + 100 * std::sin((u + v + variant * 9) / 19.0));
      float d = 1.f + 4.f * (1.f - float(v) / H) + 0.2f * variant;
      if (u > 90 && u < 170 && v > 60 && v < 140) d = 1.5f;
      t.depth[i] = (i % 11 == 0) ? 0.f : d;
    }
  Frame& f = t.frame;
  f.rgb = t.rgb.data();
  f.depth = t.depth.data();
  f.fx = f.fy = 211.5f;
  f.cx = 127.5f;
  f.cy = 95.5f;
  f.has_pose = true;
  f.pose = {1, 0, 0, 0.1 * variant, 0, 0, 1, 0, 0, -1, 0, 1.4, 0, 0, 0, 1};
  return t;
}

}  // namespace mmism::test
