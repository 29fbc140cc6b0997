// Scene reader (src/io/scene.h) on synthetic scenes and on crafted broken ones: every error
// must name the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/io/scene.h"
#include "src/io/synth.h"
#include "tests/common/text_file.h"

namespace fs = std::filesystem;
using namespace mmism::io;

namespace {

fs::path g_root;

using mmism::test::read_text;
using mmism::test::write_text;

// A fresh copy of synthetic scene 41000001 under g_root/<name>/41000001.
fs::path copy_scene(const std::string& name) {
  const fs::path dst = g_root / name / "41000001";
  fs::remove_all(g_root / name);
  fs::create_directories(dst.parent_path());
  fs::copy(g_root / "synth" / "41000001", dst, fs::copy_options::recursive);
  return dst;
}
fs::path frames_dir(const fs::path& scene) { return scene / "41000001_frames"; }

// Expects `fn` to throw E whose message contains every string in `parts`.
template <class E, class F>
void expect_error(F fn, std::vector<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no exception; expected one mentioning " << parts[0];
  } catch (const E& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos)
          << "message '" << e.what() << "' lacks '" << p << "'";
  }
}

Scene the_scene(const fs::path& dir) {
  auto s = find_scenes(dir.string());
  EXPECT_EQ(s.size(), 1u);
  return s.at(0);
}

const FrameRef& frame_at(const Scene& s, const std::string& ts) {
  for (const auto& f : s.frames)
    if (f.ts == ts) return f;
  throw std::runtime_error("no frame " + ts);
}

Eigen::Matrix4d as_matrix(const std::array<double, 16>& a) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = a[r * 4 + c];
  return m;
}

class Env : public ::testing::Environment {
 public:
  void SetUp() override {
    g_root = fs::temp_directory_path() / ("mmism_io_reader_" + std::to_string(::getpid()));
    fs::remove_all(g_root);
    SynthOptions o;
    o.scenes = 2;
    o.frames = 6;
    o.seed = 7;
    write_synthetic_scenes((g_root / "synth").string(), o);
  }
  void TearDown() override { fs::remove_all(g_root); }
};
const auto* g_env = ::testing::AddGlobalTestEnvironment(new Env);

}  // namespace

TEST(Timestamps, ParseAndFormatWithoutFloatTrouble) {
  long long ms = 0;
  ASSERT_TRUE(parse_timestamp_ms("305.244", &ms));
  EXPECT_EQ(ms, 305244);
  ASSERT_TRUE(parse_timestamp_ms("305.2445", &ms));
  EXPECT_EQ(ms, 305245);  // rounded half up
  ASSERT_TRUE(parse_timestamp_ms("1000", &ms));
  EXPECT_EQ(ms, 1000000);
  ASSERT_TRUE(parse_timestamp_ms("0.1", &ms));
  EXPECT_EQ(ms, 100);
  EXPECT_FALSE(parse_timestamp_ms("abc", &ms));
  EXPECT_FALSE(parse_timestamp_ms("12.3x", &ms));
  EXPECT_FALSE(parse_timestamp_ms("", &ms));
  EXPECT_EQ(format_timestamp_ms(305244), "305.244");
  EXPECT_EQ(format_timestamp_ms(999), "0.999");
  EXPECT_EQ(format_timestamp_ms(1000000 - 1), "999.999");
  EXPECT_EQ(normalize_label("tv monitor"), "tv_monitor");
  EXPECT_EQ(normalize_label("a-b/c d"), "a_b_c_d");
}

TEST(FindScenes, RootWithTwoScenesSortedWithFramesSortedByTime) {
  const auto scenes = find_scenes((g_root / "synth").string());
  ASSERT_EQ(scenes.size(), 2u);
  EXPECT_EQ(scenes[0].video_id, "41000001");
  EXPECT_EQ(scenes[1].video_id, "41000002");
  for (const auto& s : scenes) {
    ASSERT_EQ(s.frames.size(), 6u);
    for (size_t i = 0; i < s.frames.size(); ++i) {
      EXPECT_EQ(s.frames[i].ts, format_timestamp_ms(1000000 + 100 * static_cast<long long>(i)));
      EXPECT_NEAR(s.frames[i].time, 1000.0 + 0.1 * i, 1e-9);
      EXPECT_TRUE(fs::exists(s.frames[i].rgb_path));
    }
    EXPECT_FALSE(s.annotation_path.empty());
    EXPECT_FALSE(s.traj_path.empty());
    EXPECT_EQ(fs::path(s.frames_dir).filename().string(), s.video_id + "_frames");
  }
}

TEST(FindScenes, OneSceneFolderAndUnusablePaths) {
  const auto s = find_scenes((g_root / "synth" / "41000002").string());
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].video_id, "41000002");
  const auto slash = find_scenes((g_root / "synth" / "41000002").string() + "/");
  ASSERT_EQ(slash.size(), 1u);
  EXPECT_EQ(slash[0].video_id, "41000002");
  EXPECT_EQ(slash[0].frames.size(), 6u);
  expect_error<SceneError>([&] { find_scenes((g_root / "nope").string()); }, {"nope", "no such folder"});
  fs::create_directories(g_root / "empty_root");
  expect_error<SceneError>([&] { find_scenes((g_root / "empty_root").string()); },
                           {"empty_root", "no scenes found"});
  write_text(g_root / "a_file", "x");
  expect_error<SceneError>([&] { find_scenes((g_root / "a_file").string()); }, {"a_file", "not a folder"});
}

TEST(FindScenes, IgnoresStrayFilesAndSortsByTimeNotName) {
  const fs::path dir = copy_scene("stray");
  const fs::path rgb = frames_dir(dir) / "lowres_wide";
  write_text(rgb / "notes.txt", "x");
  write_text(rgb / "41000001_abc.png", "x");
  write_text(rgb / "41000001_1000.000.png.tmp123", "x");
  // 999.9 sorts after 1000.000 as a string but before it in time
  fs::copy_file(rgb / "41000001_1000.000.png", rgb / "41000001_999.9.png");
  const Scene s = the_scene(dir);
  ASSERT_EQ(s.frames.size(), 7u);
  EXPECT_EQ(s.frames[0].ts, "999.9");
  EXPECT_EQ(s.frames[1].ts, "1000.000");
}

TEST(LoadFrame, SyntheticFrameAtNativeSize) {
  const Scene s = the_scene(g_root / "synth" / "41000001");
  const Trajectory traj = Trajectory::load(s.traj_path);
  EXPECT_EQ(traj.size(), 6u);
  EXPECT_TRUE(traj.bad_lines().empty());
  const LoadedFrame f = load_frame(s, s.frames[2], traj, 256, 192);
  EXPECT_EQ(f.image_id, "41000001_1000.200");
  ASSERT_EQ(f.rgb.size(), 256u * 192 * 3);
  ASSERT_EQ(f.depth.size(), 256u * 192);
  ASSERT_EQ(f.confidence.size(), 256u * 192);
  EXPECT_FLOAT_EQ(f.fx, 212.f);
  EXPECT_FLOAT_EQ(f.fy, 212.f);
  EXPECT_FLOAT_EQ(f.cx, 127.5f);
  EXPECT_FLOAT_EQ(f.cy, 95.5f);
  ASSERT_TRUE(f.pose.valid);
  const Eigen::Matrix4d T = as_matrix(f.pose.cam_to_world);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  EXPECT_NEAR(T(2, 3), 1.4, 1e-6);        // camera at 1.4 m
  EXPECT_LT(std::fabs(R(2, 2)), 0.35);    // looking roughly horizontally (forward = column 2)
  EXPECT_GT(R(2, 1), -1.0);
  EXPECT_LT(R(2, 1), -0.9);               // image down (column 1) points down in the world
  int valid = 0;
  for (float d : f.depth) valid += d > 0;
  EXPECT_GT(valid, 256 * 192 * 8 / 10);
  for (float d : f.depth) ASSERT_TRUE(d == 0 || (d > 0.2f && d < 12.f)) << d;
  int minv = 255, maxv = 0;
  for (uint8_t v : f.rgb) {
    minv = std::min<int>(minv, v);
    maxv = std::max<int>(maxv, v);
  }
  EXPECT_GT(maxv - minv, 100);
}

TEST(LoadFrame, ResizingScalesIntrinsicsOnPixelCentres) {
  const Scene s = the_scene(g_root / "synth" / "41000001");
  const Trajectory traj = Trajectory::load(s.traj_path);
  const LoadedFrame half = load_frame(s, s.frames[0], traj, 128, 96);
  EXPECT_EQ(half.rgb.size(), 128u * 96 * 3);
  EXPECT_EQ(half.depth.size(), 128u * 96);
  EXPECT_FLOAT_EQ(half.fx, 106.f);
  EXPECT_FLOAT_EQ(half.cx, (127.5f + 0.5f) * 0.5f - 0.5f);  // 63.5
  EXPECT_FLOAT_EQ(half.cy, (95.5f + 0.5f) * 0.5f - 0.5f);   // 47.5
  const LoadedFrame dbl = load_frame(s, s.frames[0], traj, 512, 384);
  EXPECT_FLOAT_EQ(dbl.fx, 424.f);
  EXPECT_FLOAT_EQ(dbl.cx, 255.5f);
  // depth resized nearest: values are copies of the original ones (no blending)
  const LoadedFrame full = load_frame(s, s.frames[0], traj, 256, 192);
  EXPECT_EQ(dbl.depth[(2 * 50) * 512 + 2 * 60], full.depth[50 * 256 + 60]);
  EXPECT_EQ(dbl.depth[(2 * 50 + 1) * 512 + 2 * 60 + 1], full.depth[50 * 256 + 60]);
  EXPECT_EQ(half.depth[20 * 128 + 30], full.depth[(2 * 20 + 1) * 256 + 2 * 30 + 1]);
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 0, 192); }, {"requested size"});
}

TEST(LoadFrame, LargerImageOnDiskIsShrunkAndKRelativeToThePincam) {
  const fs::path dir = copy_scene("large");
  const fs::path fd = frames_dir(dir);
  // a 512x384 RGB, its pincam for 512x384; reading at 256x192 must give the native K
  std::vector<uint8_t> rgb(512 * 384 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>((i * 7) % 251);
  write_png_atomic((fd / "lowres_wide" / "41000001_1000.000.png").string(), 512, 384, 3, 8, rgb.data());
  write_text(fd / "lowres_wide_intrinsics" / "41000001_1000.000.pincam", "512 384 424 424 255.5 191.5\n");
  const Scene s = the_scene(dir);
  const LoadedFrame f = load_frame(s, s.frames[0], Trajectory(), 256, 192);
  EXPECT_EQ(f.rgb.size(), 256u * 192 * 3);
  EXPECT_FLOAT_EQ(f.fx, 212.f);
  EXPECT_FLOAT_EQ(f.cx, 127.5f);
  EXPECT_FLOAT_EQ(f.cy, 95.5f);
  EXPECT_FALSE(f.pose.valid);  // no trajectory given
}

// A PNG written by hand (stored deflate blocks), independent of OpenCV's channel order: the
// reader must return the file's R, G, B in that order.
namespace {
uint32_t crc32(const std::string& s) {
  uint32_t c = 0xffffffffu;
  for (unsigned char ch : s) {
    c ^= ch;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}
std::string be32(uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}
std::string png_chunk(const std::string& type, const std::string& data) {
  return be32(static_cast<uint32_t>(data.size())) + type + data + be32(crc32(type + data));
}
std::string hand_made_rgb_png(int w, int h, const std::vector<uint8_t>& rgb) {
  std::string raw;
  for (int y = 0; y < h; ++y) {
    raw += '\0';  // filter: none
    raw.append(reinterpret_cast<const char*>(rgb.data()) + y * w * 3, w * 3);
  }
  uint32_t a = 1, b = 0;
  for (unsigned char ch : raw) {
    a = (a + ch) % 65521;
    b = (b + a) % 65521;
  }
  std::string z = "\x78\x01";
  z += '\x01';  // final stored block (raw is < 65535 bytes here)
  const uint16_t len = static_cast<uint16_t>(raw.size()), nlen = static_cast<uint16_t>(~len);
  z += static_cast<char>(len & 0xff);
  z += static_cast<char>(len >> 8);
  z += static_cast<char>(nlen & 0xff);
  z += static_cast<char>(nlen >> 8);
  z += raw + be32((b << 16) | a);
  std::string ihdr = be32(w) + be32(h);
  ihdr += '\x08';  // bit depth
  ihdr += '\x02';  // colour type RGB
  ihdr += std::string(3, '\0');
  return std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + png_chunk("IDAT", z) +
         png_chunk("IEND", "");
}
}  // namespace

TEST(LoadFrame, RgbComesOutInTheFilesChannelOrder) {
  const fs::path dir = copy_scene("colour");
  const fs::path fd = frames_dir(dir);
  std::vector<uint8_t> rgb(8 * 4 * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = 200;
    rgb[i + 1] = 100;
    rgb[i + 2] = 10;
  }
  rgb[3] = 7;  // pixel (1, 0): R = 7
  write_text(fd / "lowres_wide" / "41000001_1000.000.png", hand_made_rgb_png(8, 4, rgb));
  write_text(fd / "lowres_wide_intrinsics" / "41000001_1000.000.pincam", "8 4 6 6 3.5 1.5\n");
  fs::remove(fd / "lowres_depth" / "41000001_1000.000.png");
  fs::remove(fd / "confidence" / "41000001_1000.000.png");
  const Scene s = the_scene(dir);
  const LoadedFrame f = load_frame(s, s.frames[0], Trajectory(), 8, 4);
  ASSERT_EQ(f.rgb.size(), rgb.size());
  EXPECT_EQ(f.rgb, rgb);
  EXPECT_FLOAT_EQ(f.fx, 6.f);
}

TEST(LoadFrame, MissingPincamNamesTheFile) {
  const fs::path dir = copy_scene("nopincam");
  fs::remove(frames_dir(dir) / "lowres_wide_intrinsics" / "41000001_1000.100.pincam");
  const Scene s = the_scene(dir);
  expect_error<FrameError>([&] { load_frame(s, s.frames[1], Trajectory(), 256, 192); },
                           {"41000001_1000.100.pincam", "missing intrinsics"});
  EXPECT_NO_THROW(load_frame(s, s.frames[0], Trajectory(), 256, 192));  // the rest still loads
}

TEST(LoadFrame, PincamLookupTriesTsMinusThenPlusOneMillisecond) {
  const fs::path dir = copy_scene("pincam_pm");
  const fs::path kd = frames_dir(dir) / "lowres_wide_intrinsics";
  fs::remove(kd / "41000001_1000.100.pincam");
  fs::remove(kd / "41000001_1000.200.pincam");
  fs::remove(kd / "41000001_1000.300.pincam");
  write_text(kd / "41000001_1000.099.pincam", "256 192 200 200 120 90\n");  // ts - 0.001
  write_text(kd / "41000001_1000.201.pincam", "256 192 210 210 121 91\n");  // ts + 0.001
  write_text(kd / "41000001_1000.199.pincam", "256 192 190 190 119 89\n");  // wins over +0.001
  write_text(kd / "41000001_1000.201.pincam", "256 192 210 210 121 91\n");
  write_text(kd / "41000001_1000.302.pincam", "256 192 230 230 122 92\n");  // too far
  const Scene s = the_scene(dir);
  Intrinsics k = read_pincam(s, frame_at(s, "1000.100"));
  EXPECT_EQ(k.fx, 200);
  EXPECT_NE(k.path.find("1000.099"), std::string::npos);
  k = read_pincam(s, frame_at(s, "1000.200"));
  EXPECT_EQ(k.fx, 190);
  fs::remove(kd / "41000001_1000.199.pincam");
  k = read_pincam(s, frame_at(s, "1000.200"));
  EXPECT_EQ(k.fx, 210);
  expect_error<FrameError>([&] { read_pincam(s, frame_at(s, "1000.300")); },
                           {"41000001_1000.300.pincam", "missing"});
  const LoadedFrame f = load_frame(s, frame_at(s, "1000.100"), Trajectory(), 256, 192);
  EXPECT_FLOAT_EQ(f.fx, 200.f);
  EXPECT_FLOAT_EQ(f.cx, 120.f);
}

TEST(LoadFrame, BadPincamContentNamesTheFile) {
  const fs::path dir = copy_scene("badpincam");
  const fs::path p = frames_dir(dir) / "lowres_wide_intrinsics" / "41000001_1000.000.pincam";
  const Scene s = the_scene(dir);
  write_text(p, "256 192 212 212 127.5\n");
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], Trajectory(), 256, 192); },
                           {p.string(), "expected 6 numbers"});
  write_text(p, "256 192 nan 212 127.5 95.5\n");
  expect_error<FrameError>([&] { read_pincam(s, s.frames[0]); }, {p.string()});
  write_text(p, "256 192 212 x 127.5 95.5\n");
  expect_error<FrameError>([&] { read_pincam(s, s.frames[0]); }, {p.string(), "not a number"});
}

TEST(LoadFrame, CorruptOrWrongImagesNameTheFile) {
  const fs::path dir = copy_scene("corrupt");
  const fs::path fd = frames_dir(dir);
  const fs::path rgb0 = fd / "lowres_wide" / "41000001_1000.000.png";
  const fs::path rgb1 = fd / "lowres_wide" / "41000001_1000.100.png";
  const fs::path depth2 = fd / "lowres_depth" / "41000001_1000.200.png";
  const fs::path rgb3 = fd / "lowres_wide" / "41000001_1000.300.png";
  const fs::path conf4 = fd / "confidence" / "41000001_1000.400.png";
  write_text(rgb0, "this is not a png at all");
  const std::string full = read_text(rgb1);
  write_text(rgb1, full.substr(0, 60));  // truncated PNG
  std::vector<uint8_t> gray(256 * 192, 100);
  write_png_atomic(depth2.string(), 256, 192, 1, 8, gray.data());  // 8-bit depth
  std::vector<uint16_t> rgb16(256 * 192 * 3, 1000);
  write_png_atomic(rgb3.string(), 256, 192, 3, 16, rgb16.data());  // 16-bit RGB
  std::vector<uint16_t> conf16(256 * 192, 2);
  write_png_atomic(conf4.string(), 256, 192, 1, 16, conf16.data());
  const Scene s = the_scene(dir);
  const Trajectory traj = Trajectory::load(s.traj_path);
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 256, 192); }, {rgb0.string(), "cannot decode"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[1], traj, 256, 192); }, {rgb1.string()});
  expect_error<FrameError>([&] { load_frame(s, s.frames[2], traj, 256, 192); },
                           {depth2.string(), "wrong bit depth", "8-bit"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[3], traj, 256, 192); },
                           {rgb3.string(), "expected 8-bit 3-channel"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[4], traj, 256, 192); }, {conf4.string()});
  EXPECT_NO_THROW(load_frame(s, s.frames[5], traj, 256, 192));
  expect_error<FrameError>([&] { read_depth_png_mm((fd / "lowres_depth" / "nope.png").string()); },
                           {"nope.png", "missing"});
}

TEST(LoadFrame, DepthAndConfidenceAreOptional) {
  const fs::path dir = copy_scene("nodepth");
  fs::remove(frames_dir(dir) / "lowres_depth" / "41000001_1000.000.png");
  fs::remove_all(frames_dir(dir) / "confidence");
  const Scene s = the_scene(dir);
  const LoadedFrame f = load_frame(s, s.frames[0], Trajectory(), 256, 192);
  EXPECT_TRUE(f.depth.empty());
  EXPECT_TRUE(f.confidence.empty());
  EXPECT_EQ(f.rgb.size(), 256u * 192 * 3);
}

// `mmism run` reads no confidence (the model takes none): then the file is not even opened, so
// a broken one does not fail the frame, and the rest of the frame is what a full read gives.
TEST(LoadFrame, WithoutConfidenceTheFileIsNotRead) {
  const fs::path dir = copy_scene("noconf");
  const fs::path conf0 = frames_dir(dir) / "confidence" / "41000001_1000.000.png";
  const Scene s = the_scene(dir);
  const Trajectory traj = Trajectory::load(s.traj_path);
  const LoadedFrame full = load_frame(s, s.frames[0], traj, 256, 192);
  ASSERT_EQ(full.confidence.size(), 256u * 192);
  write_text(conf0, "not a png");
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 256, 192); }, {conf0.string()});
  const LoadedFrame f = load_frame(s, s.frames[0], traj, 256, 192, false, /*read_confidence=*/false);
  EXPECT_TRUE(f.confidence.empty());
  EXPECT_EQ(f.rgb, full.rgb);
  EXPECT_EQ(f.depth, full.depth);
  EXPECT_EQ(f.pose.cam_to_world, full.pose.cam_to_world);
  EXPECT_EQ(f.fx, full.fx);
}

TEST(Trajectory, NaNOrWrongCountSpoilsOnlyThatLine) {
  const fs::path dir = copy_scene("nantraj");
  const fs::path tp = frames_dir(dir) / "lowres_wide.traj";
  std::vector<std::string> lines;
  {
    std::istringstream in(read_text(tp));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), 6u);
  lines[2] = "1000.200 nan 0.1 0.2 1 2 3";   // line 3: NaN
  lines[4] = "1000.400 0.1 0.2 1 2 3";       // line 5: 6 numbers
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  write_text(tp, text);
  const Scene s = the_scene(dir);
  const Trajectory traj = Trajectory::load(s.traj_path);
  ASSERT_EQ(traj.bad_lines().size(), 2u);
  EXPECT_EQ(traj.bad_lines()[0].line, 3);
  EXPECT_EQ(traj.bad_lines()[1].line, 5);
  expect_error<FrameError>([&] { load_frame(s, s.frames[2], traj, 256, 192); },
                           {tp.string() + ":3", "NaN"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[4], traj, 256, 192); },
                           {tp.string() + ":5", "expected 7 numbers"});
  for (int i : {0, 1, 3, 5}) {
    const LoadedFrame f = load_frame(s, s.frames[i], traj, 256, 192);
    EXPECT_TRUE(f.pose.valid) << i;
  }
}

TEST(Trajectory, UnreadableTimestampFailsOnlyFramesWithoutAGoodMatch) {
  const fs::path tp = g_root / "garbage.traj";
  write_text(tp, "1000.000 0 0 0 0 0 0\nabc 0 0 0 0 0 0\n");
  const Trajectory traj = Trajectory::load(tp.string());
  EXPECT_TRUE(traj.lookup(1000.0).valid);
  expect_error<FrameError>([&] { traj.lookup(1000.5); }, {tp.string() + ":2", "not a number"});
  expect_error<FrameError>([&] { Trajectory::load((g_root / "missing.traj").string()); },
                           {"missing.traj", "missing trajectory file"});
}

TEST(Trajectory, HugeButFiniteValuesGiveAFinitePoseOrABadLine) {
  // Found by fuzz_traj: a rotation vector of 1e159 rad overflowed the plain norm (NaN pose).
  const fs::path tp = g_root / "huge.traj";
  write_text(tp,
             "1000.000 1e159 0 0 1e5 -1e5 0\n"
             "1000.100 0 0 0 1e308 1e308 1e308\n"
             "1000.200 0 0 0 0 0 0\n"
             "1000.300 0 0 0.7853981633974483 1.7e308 1.7e308 0\n");  // rotated: overflows
  const Trajectory traj = Trajectory::load(tp.string());
  ASSERT_EQ(traj.bad_lines().size(), 1u);
  EXPECT_EQ(traj.bad_lines()[0].line, 4);
  expect_error<FrameError>([&] { traj.lookup(1000.3); }, {tp.string() + ":4", "too large"});
  const Pose p = traj.lookup(1000.0);
  ASSERT_TRUE(p.valid);
  for (double v : p.cam_to_world) EXPECT_TRUE(std::isfinite(v));
  const Pose q = traj.lookup(1000.1);  // -R t is finite here (identity R): kept
  ASSERT_TRUE(q.valid);
  for (double v : q.cam_to_world) EXPECT_TRUE(std::isfinite(v));
  for (double t : {1000.05, 1000.15}) {  // interpolated between the lines
    const Pose r = traj.lookup(t);
    if (!r.valid) continue;
    for (double v : r.cam_to_world) EXPECT_TRUE(std::isfinite(v)) << t;
  }
}

TEST(Trajectory, NoTrajMeansNoPose) {
  const fs::path dir = copy_scene("notraj");
  fs::remove(frames_dir(dir) / "lowres_wide.traj");
  const Scene s = the_scene(dir);
  EXPECT_TRUE(s.traj_path.empty());
  const LoadedFrame f = load_frame(s, s.frames[0], Trajectory(), 256, 192);
  EXPECT_FALSE(f.pose.valid);
}

TEST(Trajectory, WorldToCameraIsInverted) {
  const fs::path tp = g_root / "inv.traj";
  const Eigen::Vector3d aa(0.3, -0.5, 1.1), t(0.7, -1.2, 2.5);
  std::ostringstream line;
  line.precision(17);
  line << "12.345 " << aa.x() << " " << aa.y() << " " << aa.z() << " " << t.x() << " " << t.y()
       << " " << t.z() << "\n";
  write_text(tp, line.str());
  const Pose p = Trajectory::load(tp.string()).lookup(12.345);
  ASSERT_TRUE(p.valid);
  const Eigen::Matrix3d R_wc = Eigen::AngleAxisd(aa.norm(), aa.normalized()).toRotationMatrix();
  const Eigen::Matrix4d T = as_matrix(p.cam_to_world);
  for (const Eigen::Vector3d& pw : {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-4, 0.5, 0)}) {
    const Eigen::Vector3d pc = R_wc * pw + t;  // world -> camera as the file says
    const Eigen::Vector3d back = T.topLeftCorner<3, 3>() * pc + T.topRightCorner<3, 1>();
    EXPECT_LT((back - pw).norm(), 1e-12);
  }
  EXPECT_EQ(T(3, 3), 1.0);
}

TEST(Trajectory, MatchingWithinFiveMillisecondsAndInterpolation) {
  const fs::path tp = g_root / "match.traj";
  // translations only (identity rotation): camera centre = -t
  write_text(tp,
             "1000.004 0 0 0 -1 0 0\n"      // frame 1000.000: only neighbour, 4 ms away
             "1000.094 0 0 0 -2 0 0\n"      // frame 1000.100: both 6 ms away -> no pose
             "1000.106 0 0 0 -3 0 0\n"
             "1000.197 0 0 0.2 -4 0 0\n"    // frame 1000.200: interpolated 3 ms each side
             "1000.203 0 0 0.4 0 -4 0\n"
             "1000.298 0 0 0 -6 0 0\n"      // frame 1000.300: exact line below wins
             "1000.3002 0 0 0 -7 0 0\n");
  const Trajectory traj = Trajectory::load(tp.string());
  Pose p = traj.lookup(1000.000);
  ASSERT_TRUE(p.valid);
  EXPECT_NEAR(p.cam_to_world[3], 1.0, 1e-12);
  EXPECT_FALSE(traj.lookup(1000.100).valid);
  p = traj.lookup(1000.300);
  ASSERT_TRUE(p.valid);
  EXPECT_NEAR(p.cam_to_world[3], 7.0, 1e-12);

  p = traj.lookup(1000.200);
  ASSERT_TRUE(p.valid);
  // expected: rotation Rz(-0.3) (slerp halfway between the inverses of Rz(0.2) and Rz(0.4)),
  // centre halfway between c_a = -Rz(0.2)^T (-4,0,0) and c_b = -Rz(0.4)^T (0,-4,0)
  const Eigen::Matrix3d Ra = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Rb = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d ca = -Ra.transpose() * Eigen::Vector3d(-4, 0, 0);
  const Eigen::Vector3d cb = -Rb.transpose() * Eigen::Vector3d(0, -4, 0);
  const Eigen::Vector3d c = 0.5 * (ca + cb);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix4d T = as_matrix(p.cam_to_world);
  EXPECT_LT((T.topLeftCorner<3, 3>() - R).norm(), 1e-9);
  EXPECT_LT((T.topRightCorner<3, 1>() - c).norm(), 1e-9);

  // 1000.200 ± 4 ms: single neighbour; 6 ms: none
  write_text(tp, "1000.204 0 0 0 -1 0 0\n");
  EXPECT_TRUE(Trajectory::load(tp.string()).lookup(1000.200).valid);
  write_text(tp, "1000.196 0 0 0 -1 0 0\n");
  EXPECT_TRUE(Trajectory::load(tp.string()).lookup(1000.200).valid);
  write_text(tp, "1000.206 0 0 0 -1 0 0\n1000.194 0 0 0 -1 0 0\n");
  EXPECT_FALSE(Trajectory::load(tp.string()).lookup(1000.200).valid);
}

TEST(FindScenes, RawLayout) {
  const fs::path src = copy_scene("raw_src");
  const fs::path dst = g_root / "raw" / "41000001";
  fs::remove_all(g_root / "raw");
  fs::create_directories(dst);
  for (const auto& e : fs::directory_iterator(frames_dir(src)))
    fs::copy(e.path(), dst / e.path().filename(), fs::copy_options::recursive);
  fs::copy_file(src / "41000001_3dod_annotation.json", dst / "41000001_3dod_annotation.json");
  for (const fs::path& p : {dst, g_root / "raw"}) {
    const auto scenes = find_scenes(p.string());
    ASSERT_EQ(scenes.size(), 1u);
    const Scene& s = scenes[0];
    EXPECT_EQ(s.video_id, "41000001");
    EXPECT_EQ(fs::path(s.frames_dir), fs::path(s.dir));
    EXPECT_EQ(s.frames.size(), 6u);
    EXPECT_FALSE(s.traj_path.empty());
    const LoadedFrame f = load_frame(s, s.frames[1], Trajectory::load(s.traj_path), 256, 192);
    EXPECT_TRUE(f.pose.valid);
    EXPECT_EQ(f.depth.size(), 256u * 192);
  }
}

TEST(Annotation, SyntheticBoxesAndLabelNormalisation) {
  const auto boxes = read_annotation((g_root / "synth" / "41000001" / "41000001_3dod_annotation.json").string());
  ASSERT_GE(boxes.size(), 4u);
  for (const auto& b : boxes) {
    EXPECT_FALSE(b.label.empty());
    EXPECT_NEAR(b.axes[8], 1.0, 1e-12);  // axis 2 vertical
    EXPECT_NEAR(b.centroid[2], b.lengths[2] / 2, 1e-9);
  }
  const fs::path p = g_root / "labels.json";
  write_text(p, R"({"data": [{"uid": "x", "label": "tv monitor", "segments": {"obbAligned": {
      "centroid": [1, 2, 3], "axesLengths": [0.1, 0.2, 0.3],
      "normalizedAxes": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}},
      {"label": "a-b/c", "segments": {"obbAligned": {"centroid": [0, 0, 0], "axesLengths": [1, 1, 1],
      "normalizedAxes": [0, 1, 0, -1, 0, 0, 0, 0, 1]}}}]})");
  const auto b = read_annotation(p.string());
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].label, "tv_monitor");
  EXPECT_EQ(b[1].label, "a_b_c");
  EXPECT_EQ(b[0].centroid[1], 2);
  EXPECT_EQ(b[0].lengths[2], 0.3);
  EXPECT_EQ(b[1].axes[1], 1);
  EXPECT_EQ(b[1].axes[3], -1);
}

TEST(Annotation, EmptyOrMissingDataIsNoBoxesMalformedNamesTheFile) {
  const fs::path p = g_root / "ann.json";
  write_text(p, R"({"data": []})");
  EXPECT_TRUE(read_annotation(p.string()).empty());
  write_text(p, R"({"stats": {}})");
  EXPECT_TRUE(read_annotation(p.string()).empty());
  write_text(p, R"({"data": null})");
  EXPECT_TRUE(read_annotation(p.string()).empty());
  EXPECT_TRUE(read_annotation("").empty());
  write_text(p, R"({"data": [ {"label": "chair", )");
  expect_error<SceneError>([&] { read_annotation(p.string()); }, {p.string(), "malformed JSON"});
  write_text(p, R"({"data": [{"label": "chair", "segments": {"obbAligned": {"centroid": [1, 2],
      "axesLengths": [1, 1, 1], "normalizedAxes": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}}]})");
  expect_error<SceneError>([&] { read_annotation(p.string()); }, {p.string(), "data[0]", "centroid"});
  write_text(p, R"({"data": [{"label": "chair"}]})");
  expect_error<SceneError>([&] { read_annotation(p.string()); }, {p.string(), "obbAligned"});
  write_text(p, "[1, 2]");
  expect_error<SceneError>([&] { read_annotation(p.string()); }, {p.string()});
  expect_error<SceneError>([&] { read_annotation((g_root / "none.json").string()); }, {"none.json"});
}

TEST(Annotation, PredictionFilesNeedAScore) {
  const fs::path p = g_root / "pred.json";
  write_text(p, R"({"image_id": "1_2", "data": [{"label": "chair", "score": 0.75, "segments": {"obbAligned": {
      "centroid": [1, 2, 3], "axesLengths": [1, 1, 1], "normalizedAxes": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}}]})");
  std::vector<float> scores;
  const auto b = read_boxes_json(p.string(), &scores);
  ASSERT_EQ(b.size(), 1u);
  ASSERT_EQ(scores.size(), 1u);
  EXPECT_FLOAT_EQ(scores[0], 0.75f);
  write_text(p, R"({"data": [{"label": "chair", "segments": {"obbAligned": {
      "centroid": [1, 2, 3], "axesLengths": [1, 1, 1], "normalizedAxes": [1, 0, 0, 0, 1, 0, 0, 0, 1]}}}]})");
  expect_error<FrameError>([&] { read_boxes_json(p.string(), &scores); }, {p.string(), "score"});
}

// ---- Reliability (issue 12) -----------------------------------------------------------------

namespace {
// A PNG signature and IHDR claiming width x height, and nothing else: a few bytes standing for a
// decompression bomb (its pixels are never reached).
std::string png_header_only(uint32_t width, uint32_t height, uint8_t bit_depth, uint8_t colour) {
  std::string s("\x89PNG\r\n\x1a\n", 8);
  auto be32 = [&](uint32_t v) {
    for (int k = 3; k >= 0; --k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
  };
  be32(13);
  s += "IHDR";
  be32(width);
  be32(height);
  s.push_back(static_cast<char>(bit_depth));
  s.push_back(static_cast<char>(colour));
  s.append(3, '\0');
  be32(0);  // CRC (not checked: the size is refused first)
  return s;
}
}  // namespace

TEST(Reliability, ImageSizeRefusedFromTheHeaderBeforeDecoding) {
  const fs::path dir = copy_scene("bomb");
  const fs::path fd = frames_dir(dir);
  const fs::path rgb0 = fd / "lowres_wide" / "41000001_1000.000.png";
  const fs::path depth1 = fd / "lowres_depth" / "41000001_1000.100.png";
  write_text(rgb0, png_header_only(30000, 30000, 8, 2));
  write_text(depth1, png_header_only(65535, 65535, 16, 0));
  const Scene s = the_scene(dir);
  const Trajectory traj = Trajectory::load(s.traj_path);
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 256, 192); },
                           {rgb0.string(), "30000x30000", "limit"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[1], traj, 256, 192); },
                           {depth1.string(), "65535x65535", "limit"});
  write_text(rgb0, png_header_only(0xFFFFFFFFu, 0xFFFFFFFFu, 8, 2));  // w·h overflows int64 (fuzz_frame)
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 256, 192); }, {rgb0.string(), "limit"});
  // The cap is configurable: a normal frame is refused below its size and read at the default.
  set_max_image_pixels(1000);
  expect_error<FrameError>([&] { load_frame(s, s.frames[2], traj, 256, 192); }, {"256x192", "limit of 1000"});
  set_max_image_pixels(0);
  EXPECT_EQ(max_image_pixels(), kDefaultMaxImagePixels);
  EXPECT_NO_THROW(load_frame(s, s.frames[2], traj, 256, 192));
}

TEST(Reliability, FrameWithoutPoseInASceneWithPosesFailsUnlessAllowed) {
  const fs::path dir = copy_scene("nopose");
  const Scene s = the_scene(dir);
  // Keep every pose but the one of frame 2 (ts 1000.200, neighbours 100 ms away).
  std::istringstream in(read_text(s.traj_path));
  std::string kept;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("1000.2", 0) != 0) kept += line + "\n";
  write_text(s.traj_path, kept);
  const Trajectory traj = Trajectory::load(s.traj_path);
  EXPECT_TRUE(load_frame(s, s.frames[1], traj, 256, 192).pose.valid);
  expect_error<FrameError>([&] { load_frame(s, s.frames[2], traj, 256, 192); },
                           {s.traj_path, "no pose", "1000.200", "--allow-missing-pose"});
  const LoadedFrame f = load_frame(s, s.frames[2], traj, 256, 192, /*allow_missing_pose=*/true);
  EXPECT_FALSE(f.pose.valid);
  EXPECT_TRUE(f.pose_missing);
}

TEST(Reliability, UnreadableIsNotMissing) {
  const fs::path dir = copy_scene("unreadable");
  const fs::path fd = frames_dir(dir);
  const fs::path rgb0 = fd / "lowres_wide" / "41000001_1000.000.png";
  const fs::path depth1 = fd / "lowres_depth" / "41000001_1000.100.png";
  const fs::path depth2 = fd / "lowres_depth" / "41000001_1000.200.png";
  const fs::path pincam3 = fd / "lowres_wide_intrinsics" / "41000001_1000.300.pincam";
  fs::remove(rgb0);
  fs::create_symlink(rgb0.filename(), rgb0);  // a symlink loop (root reads anything else)
  fs::remove(depth1);
  fs::create_directory(depth1);  // a folder where the file belongs
  fs::remove(depth2);
  fs::create_symlink(depth2.filename(), depth2);
  fs::remove(pincam3);
  fs::create_symlink(pincam3.filename(), pincam3);
  const Scene s = the_scene(dir);
  ASSERT_EQ(s.frames.size(), 6u);  // the looping RGB is a frame, not silently dropped
  const Trajectory traj = Trajectory::load(s.traj_path);
  expect_error<FrameError>([&] { load_frame(s, s.frames[0], traj, 256, 192); },
                           {rgb0.string(), "cannot read RGB image", std::strerror(ELOOP)});
  expect_error<FrameError>([&] { load_frame(s, s.frames[1], traj, 256, 192); },
                           {depth1.string(), "not a regular file"});
  expect_error<FrameError>([&] { load_frame(s, s.frames[2], traj, 256, 192); },
                           {depth2.string(), std::strerror(ELOOP)});
  expect_error<FrameError>([&] { load_frame(s, s.frames[3], traj, 256, 192); },
                           {pincam3.string(), std::strerror(ELOOP)});
  // A trajectory that is a loop is an error for every frame, not "no trajectory".
  fs::remove(s.traj_path);
  fs::create_symlink(fs::path(s.traj_path).filename(), s.traj_path);
  const Scene s2 = the_scene(dir);
  ASSERT_EQ(s2.traj_path, s.traj_path);
  expect_error<FrameError>([&] { Trajectory::load(s2.traj_path); }, {s2.traj_path, std::strerror(ELOOP)});
}

TEST(Reliability, PincamValuesBeyondFloatOrAnyCameraNameTheFile) {
  const fs::path dir = copy_scene("pincam_bounds");
  const fs::path p = frames_dir(dir) / "lowres_wide_intrinsics" / "41000001_1000.000.pincam";
  const Scene s = the_scene(dir);
  for (const char* text : {"256 192 1e39 212 127.5 95.5\n", "256 192 212 212 1e30 95.5\n",
                           "1e12 192 212 212 127.5 95.5\n"}) {
    write_text(p, text);
    expect_error<FrameError>([&] { read_pincam(s, s.frames[0]); }, {p.string()});
  }
}
