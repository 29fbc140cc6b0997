// The run panel (src/io/vis.h) drawn from a synthetic scene's ground truth (GT boxes, GT
// people, teacher labels, exact depth), so the drawing itself can be checked without a trained
// model. Set MMISM_PANEL_OUT=DIR to keep the JPEGs for looking at them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "tests/common/text_file.h"
#include "src/eval/average_precision.h"
#include "src/io/scene.h"
#include "src/io/synth.h"
#include "src/io/vis.h"

namespace fs = std::filesystem;
using namespace mmism;

namespace {

struct GtFrame {
  io::LoadedFrame frame;
  std::vector<float> depth;
  std::vector<uint8_t> labels;
  std::vector<Box3D> boxes;
  std::vector<Person> people;
};

// Frame `index` of a synthetic scene with its ground truth in the model's output types.
GtFrame load_gt(const fs::path& root, int index) {
  const io::Scene s = io::find_scenes(root.string()).at(0);
  const io::FrameRef& f = s.frames.at(index);
  GtFrame g;
  g.frame = io::load_frame(s, f, io::Trajectory::load(s.traj_path), 256, 192);
  const io::DepthMM d = io::read_depth_png_mm(io::frame_path(s, f, "gt_depth", ".png"));
  for (uint16_t mm : d.mm) g.depth.push_back(mm / 1000.f);
  g.labels = io::read_gray8_png(io::frame_path(s, f, "seg_teacher", ".png")).data;
  const auto& classes = eval::arkitscenes_classes();
  for (const auto& b : io::read_annotation(s.annotation_path)) {
    Box3D x;
    x.label = static_cast<int>(std::find(classes.begin(), classes.end(), b.label) - classes.begin());
    x.score = 1;
    x.centroid = b.centroid;
    x.axes = b.axes;
    x.lengths = b.lengths;
    g.boxes.push_back(x);
  }
  const auto coco = nlohmann::json::parse(test::read_text(fs::path(s.frames_dir) / "person_keypoints.json"));
  for (const auto& a : coco["annotations"]) {
    if (a["image_id"] != index + 1) continue;
    Person p;
    p.score = 1;
    p.x1 = a["bbox"][0];
    p.y1 = a["bbox"][1];
    p.x2 = p.x1 + a["bbox"][2].get<float>();
    p.y2 = p.y1 + a["bbox"][3].get<float>();
    for (int k = 0; k < 17; ++k)
      p.keypoints[k] = {a["keypoints"][3 * k].get<float>(), a["keypoints"][3 * k + 1].get<float>(),
                        a["keypoints"][3 * k + 2] > 0 ? 1.f : 0.f};
    g.people.push_back(p);
  }
  return g;
}

const std::vector<std::string>& ade_names() {  // the ADE20K-150 names the synthetic scenes use
  static const std::vector<std::string> n = [] {
    std::vector<std::string> v(150);
    for (int k = 0; k < 150; ++k) v[k] = "ade " + std::to_string(k);
    v[0] = "wall";
    v[3] = "floor, flooring";
    v[5] = "ceiling";
    v[12] = "person";
    for (const auto& c : eval::arkitscenes_classes()) v[io::ade20k_index_of_det_class(c)] = c;
    return v;
  }();
  return n;
}

io::PanelInput panel_input(const GtFrame& g) {
  io::PanelInput in;
  in.rgb = g.frame.rgb.data();
  in.width = g.frame.width;
  in.height = g.frame.height;
  in.depth = g.depth.data();
  in.labels = g.labels.data();
  in.people = &g.people;
  in.boxes = &g.boxes;
  in.det_class_names = &eval::arkitscenes_classes();
  in.seg_class_names = &ade_names();
  in.fx = g.frame.fx, in.fy = g.frame.fy, in.cx = g.frame.cx, in.cy = g.frame.cy;
  in.has_pose = g.frame.pose.valid;
  in.pose = g.frame.pose.cam_to_world;
  in.title = g.frame.image_id + " (ground truth)";
  return in;
}

cv::Mat decode(const std::string& jpg) {
  return cv::imdecode(std::vector<uchar>(jpg.begin(), jpg.end()), cv::IMREAD_COLOR);
}

void keep(const std::string& name, const std::string& jpg) {
  if (const char* dir = std::getenv("MMISM_PANEL_OUT")) test::write_text(fs::path(dir) / name, jpg);
}

class Panel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("mmism_panel_" + std::to_string(::getpid())));
    io::SynthOptions o;
    o.scenes = 1;
    o.frames = 3;
    o.seed = 4;
    o.min_people = 2;
    io::write_synthetic_scenes(root_->string(), o);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path* root_;
};
fs::path* Panel::root_ = nullptr;

// Share of pixels in `r` that are strongly red-dominant (the stamp's background).
double red_share(const cv::Mat& m, const cv::Rect& r) {
  int red = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) {
      const cv::Vec3b c = m.at<cv::Vec3b>(y, x);
      red += c[2] > 120 && c[1] < 60 && c[0] < 60;
    }
  return double(red) / r.area();
}

}  // namespace

TEST_F(Panel, GroundTruthPanelHasFourTiles) {
  const GtFrame g = load_gt(*root_, 1);
  ASSERT_FALSE(g.boxes.empty());
  ASSERT_FALSE(g.people.empty());
  const std::string jpg = io::render_panel_jpg(panel_input(g));
  keep("gt_panel.jpg", jpg);
  const cv::Mat m = decode(jpg);
  EXPECT_EQ(m.cols, 1024);
  EXPECT_EQ(m.rows, 768);
}

TEST_F(Panel, RandomWeightsStampEveryTile) {
  const GtFrame g = load_gt(*root_, 0);
  io::PanelInput in = panel_input(g);
  const cv::Mat plain = decode(io::render_panel_jpg(in));
  in.random_weights = true;
  const std::string jpg = io::render_panel_jpg(in);
  keep("random_panel.jpg", jpg);
  const cv::Mat stamped = decode(jpg);
  for (int tx = 0; tx < 2; ++tx)
    for (int ty = 0; ty < 2; ++ty) {
      const cv::Rect corner(tx * 512 + 512 - 150, ty * 384 + 384 - 26, 140, 16);  // the stamp's place
      EXPECT_GT(red_share(stamped, corner), 0.3) << "tile " << tx << "," << ty;
      EXPECT_LT(red_share(plain, corner), 0.3) << "tile " << tx << "," << ty;
    }
}

TEST_F(Panel, OnlyConfidentDetectionsAreDrawn) {
  const GtFrame g = load_gt(*root_, 1);
  io::PanelInput in = panel_input(g);
  std::vector<Box3D> none;
  std::vector<Person> nobody;
  in.boxes = &none;
  in.people = &nobody;
  const std::string empty = io::render_panel_jpg(in);
  // Below the threshold: drawn as nothing.
  std::vector<Box3D> weak = g.boxes;
  for (auto& b : weak) b.score = 0.1f;
  std::vector<Person> weak_people = g.people;
  for (auto& p : weak_people) p.score = 0.1f;
  in.boxes = &weak;
  in.people = &weak_people;
  EXPECT_EQ(io::render_panel_jpg(in), empty);
  // Above it: drawn; and at most max_boxes of them (the best).
  in.boxes = &g.boxes;
  in.people = &g.people;
  const std::string all = io::render_panel_jpg(in);
  EXPECT_NE(all, empty);
  in.max_boxes = 0;
  in.max_people = 0;
  EXPECT_EQ(io::render_panel_jpg(in), empty);
}
