// The `mmism run` writers, read back by the project's own readers (scene.h: the same code
// `mmism eval` and the scene loader use): depth PNG in mm, labels, boxes JSON, .traj
// (world->camera angle-axis, as the ARKitScenes files), PLY, atomic replace.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/io/scene.h"
#include "src/io/vis.h"
#include "src/io/write.h"

namespace {

std::string temp_dir() {
  static std::string dir = [] {
    char t[] = "/tmp/mmism_writers_XXXXXX";
    return std::string(::mkdtemp(t));
  }();
  return dir;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Writers, DepthPngIsMillimetres) {
  const int W = 8, H = 4;
  std::vector<float> d(W * H, 1.f);
  d[0] = 0.f;
  d[1] = std::nanf("");
  d[2] = -2.f;
  d[3] = 1.2344f;  // -> 1234 mm
  d[4] = 1.2346f;  // -> 1235 mm
  d[5] = 70.f;     // clamps to 65535
  d[6] = 0.0004f;  // rounds to 0
  const std::string p = temp_dir() + "/d.png";
  mmism::io::write_depth_png(p, d.data(), W, H);
  auto back = mmism::io::read_depth_png_mm(p);
  ASSERT_EQ(back.width, W);
  ASSERT_EQ(back.height, H);
  EXPECT_EQ(back.mm[0], 0);
  EXPECT_EQ(back.mm[1], 0);
  EXPECT_EQ(back.mm[2], 0);
  EXPECT_EQ(back.mm[3], 1234);
  EXPECT_EQ(back.mm[4], 1235);
  EXPECT_EQ(back.mm[5], 65535);
  EXPECT_EQ(back.mm[6], 0);
  EXPECT_EQ(back.mm[7], 1000);
}

TEST(Writers, LabelsPng) {
  std::vector<uint8_t> lab(16 * 8);
  for (size_t i = 0; i < lab.size(); ++i) lab[i] = uint8_t(i % 150);
  const std::string p = temp_dir() + "/l.png";
  mmism::io::write_labels_png(p, lab.data(), 16, 8);
  auto back = mmism::io::read_gray8_png(p);
  EXPECT_EQ(back.data, lab);
}

TEST(Writers, BoxesJsonReadsBackAsPredictions) {
  mmism::Box3D b;
  b.label = 13;  // chair
  b.score = 0.75f;
  b.centroid = {1.0, 2.0, 0.45};
  b.lengths = {0.5, 0.6, 0.9};
  const double c = std::cos(0.3), s = std::sin(0.3);
  b.axes = {c, s, 0, -s, c, 0, 0, 0, 1};
  std::vector<std::string> names(17, "x");
  names[13] = "chair";
  const std::string p = temp_dir() + "/b.json";
  mmism::io::write_boxes_json(p, {b, b}, names, "41000001_1000.000");
  std::vector<float> scores;
  auto boxes = mmism::io::read_boxes_json(p, &scores);
  ASSERT_EQ(boxes.size(), 2u);
  EXPECT_EQ(boxes[0].label, "chair");
  EXPECT_FLOAT_EQ(scores[0], 0.75f);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(boxes[0].centroid[i], b.centroid[i]);
    EXPECT_DOUBLE_EQ(boxes[0].lengths[i], b.lengths[i]);
  }
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(boxes[0].axes[i], b.axes[i]);
  // An empty detection list is still a valid file.
  mmism::io::write_boxes_json(p, {}, names, "x");
  EXPECT_TRUE(mmism::io::read_boxes_json(p, &scores).empty());
}

TEST(Writers, TrajRoundTripsThroughTheSceneReader) {
  // camera->world poses; the file stores world->camera like lowres_wide.traj.
  std::vector<std::array<double, 16>> cam_to_world;
  for (int k = 0; k < 3; ++k) {
    auto T = mmism::io::rigid_from_axis_angle({0.1 * k, -0.4 + 0.2 * k, 2.9, 0.5 * k, -1.0, 1.4});
    cam_to_world.push_back(T);
  }
  std::vector<mmism::io::TrajEntry> e;
  const char* ts[] = {"1000.000", "1000.100", "1000.200"};
  for (int k = 0; k < 3; ++k) e.push_back({ts[k], mmism::io::invert_rigid(cam_to_world[k])});
  const std::string p = temp_dir() + "/t.traj";
  mmism::io::write_traj(p, e);
  auto traj = mmism::io::Trajectory::load(p);
  for (int k = 0; k < 3; ++k) {
    auto pose = traj.lookup(1000.0 + 0.1 * k);
    ASSERT_TRUE(pose.valid) << k;
    for (int i = 0; i < 16; ++i) EXPECT_NEAR(pose.cam_to_world[i], cam_to_world[k][i], 1e-7) << k << "," << i;
  }
}

TEST(Writers, RigidHelpers) {
  auto T = mmism::io::rigid_from_axis_angle({0.3, -0.2, 0.9, 1.0, 2.0, 3.0});
  auto I = mmism::io::multiply(T, mmism::io::invert_rigid(T));
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(I[i], (i % 5 == 0) ? 1.0 : 0.0, 1e-12);
  // x' = R x + t: the origin goes to t.
  EXPECT_DOUBLE_EQ(T[3], 1.0);
  EXPECT_DOUBLE_EQ(T[7], 2.0);
  EXPECT_DOUBLE_EQ(T[11], 3.0);
}

TEST(Writers, PlyAndPanel) {
  std::vector<float> depth(256 * 192, 2.5f);
  std::vector<uint8_t> rgb(256 * 192 * 3, 128), lab(256 * 192, 3);
  std::vector<float> xyz;
  std::vector<uint8_t> col;
  std::array<double, 16> pose{1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1.4, 0, 0, 0, 1};
  mmism::io::cloud_from_depth(depth.data(), rgb.data(), 256, 192, 200, 200, 127.5f, 95.5f, &pose, 0.1f,
                              10.f, 4, xyz, col);
  ASSERT_EQ(xyz.size(), 64u * 48u * 3u);
  // Pixel (0,0): camera (-127.5*2.5/200, -95.5*2.5/200, 2.5) -> world (x, z_c, 1.4 - y_c).
  EXPECT_NEAR(xyz[0], -127.5 * 2.5 / 200, 1e-5);
  EXPECT_NEAR(xyz[1], 2.5, 1e-5);
  EXPECT_NEAR(xyz[2], 1.4 + 95.5 * 2.5 / 200, 1e-5);
  const std::string p = temp_dir() + "/p.ply";
  mmism::io::write_points_ply(p, xyz, col);
  std::string ply = slurp(p);
  EXPECT_EQ(ply.rfind("ply\n", 0), 0u);
  EXPECT_NE(ply.find("element vertex 3072"), std::string::npos);
  EXPECT_NE(ply.find("binary_little_endian"), std::string::npos);

  mmism::io::PanelInput in;
  in.rgb = rgb.data();
  in.width = 256;
  in.height = 192;
  in.depth = depth.data();
  in.labels = lab.data();
  std::vector<mmism::Person> people(1);
  for (int j = 0; j < 17; ++j) people[0].keypoints[j] = {100.f + j, 50.f + 3 * j, 0.9f};
  people[0].x1 = 90, people[0].y1 = 40, people[0].x2 = 130, people[0].y2 = 120;
  std::vector<mmism::Box3D> boxes(1);
  boxes[0].centroid = {0, 3, 0.5};
  boxes[0].lengths = {1, 1, 1};
  boxes[0].axes = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  boxes[0].center = {0, 3, 0.5};
  boxes[0].size = {1, 1, 1};
  in.people = &people;
  in.boxes = &boxes;
  in.fx = in.fy = 200, in.cx = 127.5f, in.cy = 95.5f;
  in.has_pose = true;
  in.pose = pose;
  const std::string j = mmism::io::render_panel_jpg(in);
  ASSERT_GT(j.size(), 1000u);
  EXPECT_EQ(static_cast<unsigned char>(j[0]), 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(j[1]), 0xD8);
  // Without depth / labels / pose it still renders (grey tiles, default camera rotation).
  in.depth = nullptr;
  in.labels = nullptr;
  in.has_pose = false;
  EXPECT_GT(mmism::io::render_panel_jpg(in).size(), 1000u);
}

TEST(Writers, AtomicReplaceLeavesNoTemporaries) {
  const std::string dir = temp_dir() + "/atomic";
  mmism::io::make_dirs(dir + "/a/b");
  const std::string p = dir + "/a/b/f.txt";
  mmism::io::write_file_atomic(p, "one");
  mmism::io::write_file_atomic(p, "two");
  EXPECT_EQ(slurp(p), "two");
  EXPECT_TRUE(mmism::io::file_exists(p));
  std::string tmp = dir + "/a/b/.f.txt.tmp" + std::to_string(::getpid());
  struct stat st;
  EXPECT_NE(::stat(tmp.c_str(), &st), 0);
  EXPECT_THROW(mmism::io::write_file_atomic(dir + "/no/such/dir/f.txt", "x"), std::runtime_error);
}

// The temporary folder goes when the run ends.
struct CleanUp : ::testing::Environment {
  void TearDown() override { std::filesystem::remove_all(temp_dir()); }
};
const auto* const kCleanUp = ::testing::AddGlobalTestEnvironment(new CleanUp);

}  // namespace
