// mmism/frame_io.h (target mmism::io) on a hand-written one-frame ARKitScenes scene: the Frame
// it gives holds exactly the pixels, depth, K and pose written, K is scaled on resizing, and
// bad scenes and frames are mmism::Error naming the folder or file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include <mmism/frame_io.h>

namespace fs = std::filesystem;

namespace {

const std::string kId = "42000001";
const std::string kTs = "12.345";
constexpr int kW = 256, kH = 192;

fs::path g_root;

void write_file(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

uint8_t rgb_at(int u, int v, int c) { return uint8_t((u * 7 + v * 3 + c * 50) % 256); }
uint16_t depth_mm_at(int u, int v) { return (u + v) % 13 == 0 ? 0 : uint16_t(500 + 10 * u + v); }

// <root>/<id>/<id>_frames/{lowres_wide, lowres_depth, lowres_wide_intrinsics, lowres_wide.traj}
// with one kW x kH frame (or `scale` times that, for the resizing test).
fs::path write_scene(const std::string& name, int scale, bool with_depth) {
  const fs::path frames = g_root / name / kId / (kId + "_frames");
  fs::create_directories(frames / "lowres_wide");
  const int w = kW * scale, h = kH * scale;
  cv::Mat bgr(h, w, CV_8UC3), depth(h, w, CV_16UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      for (int c = 0; c < 3; ++c) bgr.at<cv::Vec3b>(v, u)[2 - c] = rgb_at(u, v, c);
      depth.at<uint16_t>(v, u) = depth_mm_at(u, v);
    }
  const std::string file = kId + "_" + kTs + ".png";
  cv::imwrite((frames / "lowres_wide" / file).string(), bgr);
  if (with_depth) {
    fs::create_directories(frames / "lowres_depth");
    cv::imwrite((frames / "lowres_depth" / file).string(), depth);
  }
  write_file(frames / "lowres_wide_intrinsics" / (kId + "_" + kTs + ".pincam"),
             std::to_string(w) + " " + std::to_string(h) + " " + std::to_string(211.5 * scale) + " " +
                 std::to_string(212.5 * scale) + " " + std::to_string(127.25 * scale) + " " +
                 std::to_string(95.75 * scale) + "\n");
  // World->camera: no rotation, translation (1, -2, 0.5): camera->world translation is minus that.
  write_file(frames / "lowres_wide.traj", kTs + " 0 0 0 1 -2 0.5\n");
  return g_root / name / kId;
}

template <class F>
void expect_error(F fn, const std::string& part) {
  try {
    fn();
    ADD_FAILURE() << "no mmism::Error (expected one mentioning '" << part << "')";
  } catch (const mmism::Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

class Env : public ::testing::Environment {
 public:
  void SetUp() override {
    g_root = fs::temp_directory_path() / ("mmism_frame_io_" + std::to_string(::getpid()));
    fs::remove_all(g_root);
  }
  void TearDown() override { fs::remove_all(g_root); }
};
const auto* g_env = ::testing::AddGlobalTestEnvironment(new Env);

TEST(FrameIo, NativeSizeFrameIsWhatWasWritten) {
  mmism::ArkitScene scene(write_scene("native", 1, true).string());
  EXPECT_EQ(scene.video_id(), kId);
  ASSERT_EQ(scene.timestamps(), std::vector<std::string>{kTs});
  mmism::FrameData d = scene.read_frame(0);
  EXPECT_EQ(d.image_id, kId + "_" + kTs);
  const mmism::Frame& f = d.frame;
  ASSERT_EQ(f.width, kW);
  ASSERT_EQ(f.height, kH);
  ASSERT_EQ(f.rgb, d.rgb.data());
  ASSERT_EQ(f.depth, d.depth.data());
  EXPECT_EQ(f.sparse_grid, nullptr);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      for (int c = 0; c < 3; ++c) ASSERT_EQ(f.rgb[(v * kW + u) * 3 + c], rgb_at(u, v, c)) << u << "," << v;
      ASSERT_FLOAT_EQ(f.depth[v * kW + u], depth_mm_at(u, v) / 1000.f) << u << "," << v;
    }
  EXPECT_FLOAT_EQ(f.fx, 211.5f);
  EXPECT_FLOAT_EQ(f.fy, 212.5f);
  EXPECT_FLOAT_EQ(f.cx, 127.25f);
  EXPECT_FLOAT_EQ(f.cy, 95.75f);
  ASSERT_TRUE(f.has_pose);
  const std::array<double, 16> want = {1, 0, 0, -1, 0, 1, 0, 2, 0, 0, 1, -0.5, 0, 0, 0, 1};
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(f.pose[i], want[i], 1e-12) << i;
  EXPECT_NEAR(f.timestamp, 12.345, 1e-9);
  // Moving keeps the Frame's pointers valid (the buffers move with it).
  mmism::FrameData moved = std::move(d);
  EXPECT_EQ(moved.frame.rgb, moved.rgb.data());
  // By timestamp, the same frame.
  EXPECT_EQ(scene.read_frame(kTs).rgb, moved.rgb);
}

TEST(FrameIo, LargerFrameIsResizedWithKOnPixelCentres) {
  mmism::ArkitScene scene(write_scene("double", 2, true).string());
  mmism::FrameData d = scene.read_frame(0);
  const mmism::Frame& f = d.frame;
  ASSERT_EQ(f.width, kW);
  ASSERT_EQ(f.height, kH);
  EXPECT_FLOAT_EQ(f.fx, 211.5f);  // (211.5 * 2) / 2
  EXPECT_FLOAT_EQ(f.fy, 212.5f);
  EXPECT_FLOAT_EQ(f.cx, (127.25f * 2 + 0.5f) / 2 - 0.5f);
  EXPECT_FLOAT_EQ(f.cy, (95.75f * 2 + 0.5f) / 2 - 0.5f);
  // Depth is resized by nearest neighbour: output pixel (u, v) is source (2u + 1, 2v + 1).
  for (int v = 0; v < kH; v += 17)
    for (int u = 0; u < kW; u += 13)
      ASSERT_FLOAT_EQ(f.depth[v * kW + u], depth_mm_at(2 * u + 1, 2 * v + 1) / 1000.f) << u << "," << v;
}

TEST(FrameIo, NoDepthFileGivesAnEmptySparseGrid) {
  mmism::ArkitScene scene(write_scene("no_depth", 1, false).string());
  mmism::FrameData d = scene.read_frame(0);
  EXPECT_TRUE(d.depth.empty());
  EXPECT_EQ(d.frame.depth, nullptr);
  ASSERT_EQ(d.frame.sparse_grid, d.sparse_grid.data());
  ASSERT_EQ(d.sparse_grid.size(), size_t(kW / 4) * (kH / 4));
  for (float v : d.sparse_grid) ASSERT_EQ(v, 0.f);
}

TEST(FrameIo, BadScenesAndFramesNameTheProblem) {
  expect_error([] { mmism::ArkitScene("/nonexistent/scene"); }, "/nonexistent/scene");
  const fs::path dir = write_scene("broken", 1, true);
  mmism::ArkitScene scene(dir.string());
  expect_error([&] { scene.read_frame(1); }, "out of range");
  expect_error([&] { scene.read_frame("99.000"); }, "no frame with timestamp 99.000");
  expect_error([&] { scene.read_frame("abc"); }, "not a frame timestamp");
  expect_error([&] { scene.read_frame(0, 250, 192); }, "multiple of 4");
  const fs::path pincam = dir / (kId + "_frames") / "lowres_wide_intrinsics" / (kId + "_" + kTs + ".pincam");
  fs::remove(pincam);
  expect_error([&] { scene.read_frame(0); }, ".pincam");
  write_file(pincam, "256 192 211.5 212.5 127.25 95.75\n");
  write_file(dir / (kId + "_frames") / "lowres_wide" / (kId + "_" + kTs + ".png"), "not a png");
  expect_error([&] { scene.read_frame(0); }, kId + "_" + kTs + ".png");
  // A root holding two scenes is not one scene.
  write_scene("two/a", 1, true);
  fs::copy(g_root / "two" / "a" / kId, g_root / "two" / "a" / "42000002", fs::copy_options::recursive);
  expect_error([&] { mmism::ArkitScene((g_root / "two" / "a").string()); }, "found 2 scenes");
}

}  // namespace
