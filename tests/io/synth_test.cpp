// Synthetic scenes (src/io/synth.h): determinism, layout and geometric consistency of the
// rendered depth / labels with the annotation and the trajectory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "src/eval/box_iou.h"
#include "src/io/scene.h"
#include "src/io/synth.h"

namespace fs = std::filesystem;
using namespace mmism::io;

namespace {

fs::path tmp(const std::string& tag) {
  const fs::path p = fs::temp_directory_path() / ("mmism_synth_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}
std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
std::map<std::string, std::string> all_files(const fs::path& root) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) m[fs::relative(e.path(), root).string()] = read_text(e.path());
  return m;
}

const std::set<std::string> kClasses = {"cabinet", "refrigerator", "shelf", "stove", "bed", "sink",
                                        "washer", "toilet", "bathtub", "oven", "dishwasher",
                                        "fireplace", "stool", "chair", "table", "tv_monitor", "sofa"};

}  // namespace

TEST(Synth, SameSeedSameBytesOtherSeedOtherScene) {
  const fs::path a = tmp("a"), b = tmp("b"), c = tmp("c");
  SynthOptions o;
  o.scenes = 2;
  o.frames = 3;
  o.seed = 11;
  const auto made = write_synthetic_scenes(a.string(), o);
  write_synthetic_scenes(b.string(), o);
  o.seed = 12;
  write_synthetic_scenes(c.string(), o);
  ASSERT_EQ(made.size(), 2u);
  EXPECT_EQ(made[0].video_id, "41000001");
  EXPECT_EQ(made[1].video_id, "41000002");
  const auto fa = all_files(a), fb = all_files(b), fc = all_files(c);
  // 2 scenes x (3 frames x 6 files + traj + annotation + person keypoints)
  EXPECT_EQ(fa.size(), 2u * (3 * 6 + 3));
  EXPECT_TRUE(fa == fb) << "same seed must give identical files";
  ASSERT_EQ(fa.size(), fc.size());
  int differ = 0;
  for (const auto& [name, bytes] : fa) differ += fc.at(name) != bytes;
  EXPECT_GT(differ, 10);
  for (const auto& [name, bytes] : fa) EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(c);
}

TEST(Synth, FilesFollowTheArkitScenesLayout) {
  const fs::path root = tmp("layout");
  SynthOptions o;
  o.scenes = 1;
  o.frames = 10;
  o.seed = 0;
  write_synthetic_scenes(root.string(), o);
  const fs::path fd = root / "41000001" / "41000001_frames";
  EXPECT_EQ(read_text(fd / "lowres_wide_intrinsics" / "41000001_1000.900.pincam"),
            "256 192 212 212 127.5 95.5\n");
  std::istringstream traj(read_text(fd / "lowres_wide.traj"));
  int n = 0;
  for (std::string line; std::getline(traj, line); ++n) {
    std::istringstream ls(line);
    std::string ts;
    ls >> ts;
    EXPECT_EQ(ts, format_timestamp_ms(1000000 + 100 * n));
    double v;
    int count = 0;
    while (ls >> v) ++count;
    EXPECT_EQ(count, 6);
  }
  EXPECT_EQ(n, 10);

  const auto scenes = find_scenes(root.string());
  ASSERT_EQ(scenes.size(), 1u);
  const Scene& s = scenes[0];
  const auto boxes = read_annotation(s.annotation_path);
  ASSERT_GE(boxes.size(), 4u);
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& b = boxes[i];
    EXPECT_TRUE(kClasses.count(b.label)) << b.label;
    EXPECT_NEAR(b.centroid[2], b.lengths[2] / 2, 1e-12);  // standing on the floor
    // yaw-only orthonormal axes, axis 2 vertical
    Eigen::Matrix3d R;
    for (int k = 0; k < 9; ++k) R(k / 3, k % 3) = b.axes[k];
    EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_EQ(b.axes[8], 1.0);
    EXPECT_EQ(b.axes[2], 0.0);
    for (size_t j = 0; j < i; ++j) EXPECT_EQ(mmism::eval::box_iou_3d(b, boxes[j]), 0.0) << i << " " << j;
  }
  fs::remove_all(root);
}

// Rendered depth and labels agree with the annotation through the trajectory: the valid depth
// of pixels labelled with an object's class back-projects into that object's box.
TEST(Synth, DepthLabelsAndBoxesAreGeometricallyConsistent) {
  const fs::path root = tmp("geom");
  SynthOptions o;
  o.scenes = 2;
  o.frames = 5;
  o.seed = 3;
  write_synthetic_scenes(root.string(), o);
  for (const Scene& s : find_scenes(root.string())) {
    const auto boxes = read_annotation(s.annotation_path);
    std::map<int, std::vector<GtBox>> by_ade;
    for (const auto& b : boxes) by_ade[ade20k_index_of_det_class(b.label)].push_back(b);
    const Trajectory traj = Trajectory::load(s.traj_path);
    long long inside = 0, labelled = 0;
    std::set<int> seen;
    for (const auto& f : s.frames) {
      const LoadedFrame fr = load_frame(s, f, traj, 256, 192);
      ASSERT_TRUE(fr.pose.valid);
      const Gray8 seg = read_gray8_png(frame_path(s, f, "seg_teacher", ".png"));
      ASSERT_EQ(seg.data.size(), 256u * 192);
      const auto& T = fr.pose.cam_to_world;
      for (int v = 0; v < 192; ++v) {
        for (int u = 0; u < 256; ++u) {
          const size_t i = static_cast<size_t>(v) * 256 + u;
          const int lab = seg.data[i];
          seen.insert(lab);
          const float d = fr.depth[i];
          EXPECT_EQ(d == 0, fr.confidence[i] == 0);
          ASSERT_LE(fr.confidence[i], 2);
          if (d <= 0 || !by_ade.count(lab)) continue;
          ++labelled;
          const double xc = (u - fr.cx) * d / fr.fx, yc = (v - fr.cy) * d / fr.fy, zc = d;
          const double p[3] = {T[0] * xc + T[1] * yc + T[2] * zc + T[3],
                               T[4] * xc + T[5] * yc + T[6] * zc + T[7],
                               T[8] * xc + T[9] * yc + T[10] * zc + T[11]};
          for (const auto& b : by_ade[lab]) {
            bool in = true;
            for (int k = 0; k < 3; ++k) {
              double along = 0;
              for (int j = 0; j < 3; ++j) along += b.axes[k * 3 + j] * (p[j] - b.centroid[j]);
              in = in && std::fabs(along) <= b.lengths[k] / 2 + 0.08;  // depth noise margin
            }
            if (in) {
              ++inside;
              break;
            }
          }
        }
      }
    }
    ASSERT_GT(labelled, 2000) << s.video_id << ": objects barely visible";
    EXPECT_GT(static_cast<double>(inside) / labelled, 0.97) << s.video_id;
    for (int lab : seen) {
      const bool known = lab == kAdeWall || lab == kAdeFloor || lab == kAdeCeiling ||
                         lab == kAdePerson || by_ade.count(lab);
      EXPECT_TRUE(known) << "unexpected teacher label " << lab;
    }
    EXPECT_TRUE(seen.count(kAdeFloor));
    EXPECT_TRUE(seen.count(kAdeWall));
  }
  fs::remove_all(root);
}

TEST(Synth, AdeIndicesOfTheClasses) {
  // ADE20K-150 (objectInfo150, 0-based): the standard positions of these names
  EXPECT_EQ(ade20k_index_of_det_class("bed"), 7);
  EXPECT_EQ(ade20k_index_of_det_class("cabinet"), 10);
  EXPECT_EQ(ade20k_index_of_det_class("table"), 15);
  EXPECT_EQ(ade20k_index_of_det_class("chair"), 19);
  EXPECT_EQ(ade20k_index_of_det_class("sofa"), 23);
  EXPECT_EQ(ade20k_index_of_det_class("shelf"), 24);
  EXPECT_EQ(ade20k_index_of_det_class("bathtub"), 37);
  EXPECT_EQ(ade20k_index_of_det_class("sink"), 47);
  EXPECT_EQ(ade20k_index_of_det_class("fireplace"), 49);
  EXPECT_EQ(ade20k_index_of_det_class("refrigerator"), 50);
  EXPECT_EQ(ade20k_index_of_det_class("toilet"), 65);
  EXPECT_EQ(ade20k_index_of_det_class("stove"), 71);
  EXPECT_EQ(ade20k_index_of_det_class("tv_monitor"), 89);
  EXPECT_EQ(ade20k_index_of_det_class("washer"), 107);
  EXPECT_EQ(ade20k_index_of_det_class("stool"), 110);
  EXPECT_EQ(ade20k_index_of_det_class("oven"), 118);
  EXPECT_EQ(ade20k_index_of_det_class("dishwasher"), 129);
  EXPECT_EQ(ade20k_index_of_det_class("door"), -1);
}

TEST(Synth, UnwritableOutputNamesThePath) {
  const fs::path f = tmp("file");
  { std::ofstream(f) << "x"; }
  SynthOptions o;
  o.scenes = 1;
  o.frames = 1;
  try {
    write_synthetic_scenes((f / "sub").string(), o);
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
  }
  fs::remove(f);
}

// person_keypoints.json is COCO person keypoints: images = the frames, every keypoint with
// v > 0 inside its annotation's bbox, num_keypoints = the count of v > 0, v = 0 written 0, 0.
TEST(Synth, PersonKeypointsAreValidCoco) {
  const fs::path root = tmp("coco");
  SynthOptions o;
  o.scenes = 3;
  o.frames = 4;
  o.seed = 7;
  o.min_people = 2;
  o.max_people = 3;
  write_synthetic_scenes(root.string(), o);
  int annotations = 0, visible = 0, occluded = 0;
  for (const auto& s : find_scenes(root.string())) {
    const auto coco = nlohmann::json::parse(read_text(fs::path(s.frames_dir) / "person_keypoints.json"));
    ASSERT_EQ(coco.at("images").size(), 4u);
    std::set<int> image_ids;
    for (const auto& im : coco["images"]) {
      image_ids.insert(im.at("id").get<int>());
      EXPECT_EQ(im.at("width"), 256);
      EXPECT_EQ(im.at("height"), 192);
      const std::string file = im.at("file_name");
      EXPECT_TRUE(fs::exists(fs::path(s.frames_dir) / file)) << file;
    }
    ASSERT_EQ(coco.at("categories").size(), 1u);
    EXPECT_EQ(coco["categories"][0].at("keypoints").size(), 17u);
    EXPECT_EQ(coco["categories"][0].at("skeleton").size(), 19u);
    std::set<int> ids;
    for (const auto& a : coco.at("annotations")) {
      ++annotations;
      EXPECT_TRUE(ids.insert(a.at("id").get<int>()).second);
      EXPECT_TRUE(image_ids.count(a.at("image_id").get<int>()));
      EXPECT_EQ(a.at("category_id"), 1);
      EXPECT_EQ(a.at("iscrowd"), 0);
      const auto& k = a.at("keypoints");
      ASSERT_EQ(k.size(), 51u);
      const auto& bb = a.at("bbox");
      const double x0 = bb[0], y0 = bb[1], x1 = x0 + bb[2].get<double>(), y1 = y0 + bb[3].get<double>();
      EXPECT_GE(x0, -0.5);
      EXPECT_GE(y0, -0.5);
      EXPECT_LE(x1, 255.5);
      EXPECT_LE(y1, 191.5);
      EXPECT_GT(a.at("area").get<double>(), 0.0);
      int labelled = 0;
      for (int j = 0; j < 17; ++j) {
        const double x = k[3 * j], y = k[3 * j + 1];
        const int v = k[3 * j + 2];
        ASSERT_TRUE(v >= 0 && v <= 2);
        if (v == 0) {
          EXPECT_EQ(x, 0.0);
          EXPECT_EQ(y, 0.0);
          continue;
        }
        ++labelled;
        (v == 2 ? visible : occluded)++;
        EXPECT_TRUE(x >= x0 && x <= x1 && y >= y0 && y <= y1) << "keypoint " << j << " outside its bbox";
      }
      EXPECT_EQ(a.at("num_keypoints"), labelled);
    }
  }
  // Enough people to make the test meaningful, and both visible and occluded keypoints occur.
  EXPECT_GE(annotations, 12);
  EXPECT_GT(visible, 50);
  EXPECT_GT(occluded, 5);
  fs::remove_all(root);
}

// A visible keypoint lies on its person's pixels (teacher label "person"), so the visibility
// flags agree with the labels and the exact depth.
TEST(Synth, VisibleKeypointsFallOnPersonPixels) {
  const fs::path root = tmp("kpvis");
  SynthOptions o;
  o.scenes = 2;
  o.frames = 2;
  o.seed = 3;
  o.min_people = 3;
  o.max_people = 3;
  write_synthetic_scenes(root.string(), o);
  int checked = 0;
  for (const auto& s : find_scenes(root.string())) {
    const auto coco = nlohmann::json::parse(read_text(fs::path(s.frames_dir) / "person_keypoints.json"));
    for (const auto& a : coco["annotations"]) {
      const std::string file = coco["images"][a["image_id"].get<int>() - 1]["file_name"];
      const std::string name = fs::path(file).filename().string();
      const Gray8 labels = read_gray8_png((fs::path(s.frames_dir) / "seg_teacher" / name).string());
      const DepthMM gt = read_depth_png_mm((fs::path(s.frames_dir) / "gt_depth" / name).string());
      const auto& k = a["keypoints"];
      for (int j = 0; j < 17; ++j) {
        if (k[3 * j + 2] != 2) continue;
        const long u = std::lround(k[3 * j].get<double>()), v = std::lround(k[3 * j + 1].get<double>());
        EXPECT_EQ(labels.data[v * 256 + u], kAdePerson);
        EXPECT_GT(gt.mm[v * 256 + u], 0);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 30);
  fs::remove_all(root);
}

// The annotation carries ARKitScenes' full key set, so its own scripts read synthetic scenes.
TEST(Synth, AnnotationHasTheArkitScenesKeySet) {
  const fs::path root = tmp("keys");
  SynthOptions o;
  o.scenes = 1;
  o.frames = 1;
  write_synthetic_scenes(root.string(), o);
  const auto ann = nlohmann::json::parse(read_text(root / "41000001" / "41000001_3dod_annotation.json"));
  for (const char* key : {"data", "stats", "comment", "confirm", "skipped"}) EXPECT_TRUE(ann.contains(key)) << key;
  EXPECT_EQ(ann["skipped"], false);
  ASSERT_GE(ann["data"].size(), 4u);
  for (const auto& box : ann["data"]) {
    for (const char* key : {"uid", "label", "modelId", "children", "objectId", "hierarchy", "isInGroup",
                            "labelType", "attributes", "segments"})
      EXPECT_TRUE(box.contains(key)) << key;
    const auto& obb = box["segments"]["obbAligned"];
    EXPECT_EQ(obb["centroid"].size(), 3u);
    EXPECT_EQ(obb["axesLengths"].size(), 3u);
    EXPECT_EQ(obb["normalizedAxes"].size(), 9u);
  }
  fs::remove_all(root);
}

// With `mesh`, <id>_3dod_mesh.ply is a valid ASCII PLY: 8 vertices and 12 triangles per box
// (room shell, furniture parts, limbs), every face index in range, vertices inside the room.
TEST(Synth, OptionalMeshIsAValidPly) {
  const fs::path root = tmp("mesh");
  SynthOptions o;
  o.scenes = 1;
  o.frames = 1;
  write_synthetic_scenes(root.string(), o);
  EXPECT_FALSE(fs::exists(root / "41000001" / "41000001_3dod_mesh.ply"));
  o.mesh = true;
  write_synthetic_scenes(root.string(), o);
  std::istringstream in(read_text(root / "41000001" / "41000001_3dod_mesh.ply"));
  std::string line;
  int nv = -1, nf = -1;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) nv = std::stoi(line.substr(15));
    if (line.rfind("element face ", 0) == 0) nf = std::stoi(line.substr(13));
  }
  ASSERT_EQ(line, "end_header");
  ASSERT_GT(nv, 8 * 5);
  EXPECT_EQ(nv % 8, 0);
  EXPECT_EQ(nf, nv / 8 * 12);
  for (int i = 0; i < nv; ++i) {
    double x, y, z;
    int r, g, b;
    ASSERT_TRUE(in >> x >> y >> z >> r >> g >> b) << "vertex " << i;
    EXPECT_TRUE(x > -0.5 && x < 8 && y > -0.5 && y < 9 && z > -0.1 && z < 3.1) << x << " " << y << " " << z;
    EXPECT_TRUE(r >= 0 && r <= 255 && g >= 0 && g <= 255 && b >= 0 && b <= 255);
  }
  for (int i = 0; i < nf; ++i) {
    int n, a, b, c;
    ASSERT_TRUE(in >> n >> a >> b >> c) << "face " << i;
    EXPECT_EQ(n, 3);
    for (int v : {a, b, c}) EXPECT_TRUE(v >= 0 && v < nv);
  }
  std::string rest;
  EXPECT_FALSE(in >> rest) << "trailing data";
  fs::remove_all(root);
}
