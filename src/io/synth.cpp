// Synthetic ARKitScenes-style scenes: layout, ray casting, sensor noise, files. See synth.h.
#include "src/io/synth.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>

#include "src/io/scene.h"
#include "src/io/synth_scene.h"

namespace mmism::io {
namespace fs = std::filesystem;

// ---- atomic file writing ------------------------------------------------------------------------

namespace {
void write_bytes_atomic(const std::string& path, const void* data, size_t n) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot rename temporary file: " + ec.message());
  }
}
}  // namespace

void write_text_atomic(const std::string& path, const std::string& text) {
  write_bytes_atomic(path, text.data(), text.size());
}

void write_png_atomic(const std::string& path, int width, int height, int channels, int bits,
                      const void* data) {
  if ((channels != 1 && channels != 3) || (bits != 8 && bits != 16) || width < 1 || height < 1)
    throw std::runtime_error(path + ": unsupported PNG layout");
  const int type = CV_MAKETYPE(bits == 8 ? CV_8U : CV_16U, channels);
  cv::Mat m(height, width, type, const_cast<void*>(data));
  cv::Mat bgr;
  if (channels == 3) cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  else bgr = m;
  std::vector<uchar> buf;
  if (!cv::imencode(".png", bgr, buf)) throw std::runtime_error(path + ": PNG encoding failed");
  write_bytes_atomic(path, buf.data(), buf.size());
}

// ---- classes ------------------------------------------------------------------------------------

namespace {
using synth::ClassInfo;
// ADE20K-150 choices: cabinet 10, refrigerator 50 ("refrigerator, icebox"), shelf 24, stove 71,
// bed 7, sink 47, washer 107 ("washer, automatic washer"), toilet 65, bathtub 37, oven 118,
// dishwasher 129, fireplace 49, stool 110, chair 19, table 15, tv_monitor 89 ("television
// receiver" — ADE also has 130 "screen", 141 "crt screen", 143 "monitor"; a TV is 89), sofa 23.
const ClassInfo kClasses[17] = {
    {"cabinet", .505, .999, 1.014, 10, 150, 110, 70},
    {"refrigerator", .687, .782, 1.695, 50, 215, 218, 222},
    {"shelf", .362, .966, 1.357, 24, 120, 82, 50},
    {"stove", .572, .744, .160, 71, 70, 70, 72},
    {"bed", 2.134, 1.549, .637, 7, 180, 70, 80},
    {"sink", .449, .498, .188, 47, 195, 200, 210},
    {"washer", .663, .619, .875, 107, 232, 232, 238},
    {"toilet", .625, .412, .726, 65, 240, 240, 236},
    {"bathtub", .788, 1.689, .581, 37, 225, 228, 215},
    {"oven", .619, .633, .714, 118, 95, 92, 98},
    {"dishwasher", .644, .584, .899, 129, 168, 170, 176},
    {"fireplace", .669, 1.489, 1.187, 49, 140, 72, 52},
    {"stool", .411, .613, .481, 110, 165, 120, 60},
    {"chair", .549, .498, .902, 19, 60, 90, 160},
    {"table", .599, .962, .619, 15, 172, 130, 88},
    {"tv_monitor", .055, .907, .579, 89, 28, 28, 34},
    {"sofa", 1.003, 1.603, .814, 23, 70, 130, 92},
};

}  // namespace

const ClassInfo& synth::class_info(int cls) { return kClasses[cls]; }

int ade20k_index_of_det_class(const std::string& label) {
  for (const auto& c : kClasses)
    if (label == c.name) return c.ade;
  return -1;
}

namespace {

using synth::V3;

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

void create_dirs(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw std::runtime_error(p.string() + ": cannot create folder: " + ec.message());
}

// The 3DOD annotation with ARKitScenes' full key set (threedod/benchmark_scripts read it).
nlohmann::json annotation_json(const std::string& id, const synth::Room& room) {
  nlohmann::json data = nlohmann::json::array();
  for (size_t k = 0; k < room.objects.size(); ++k) {
    const synth::Object& o = room.objects[k];
    nlohmann::json obb;
    obb["centroid"] = {o.centre.x(), o.centre.y(), o.centre.z()};
    obb["axesLengths"] = {2 * o.half.x(), 2 * o.half.y(), 2 * o.half.z()};
    nlohmann::json axes = nlohmann::json::array();
    for (int r = 0; r < 3; ++r)
      for (int cc = 0; cc < 3; ++cc) axes.push_back(o.A(r, cc));
    obb["normalizedAxes"] = axes;
    nlohmann::json box;
    box["uid"] = id + "-" + std::to_string(k);
    box["label"] = kClasses[o.cls].name;
    box["modelId"] = "";
    box["children"] = nlohmann::json::array();
    box["objectId"] = static_cast<int>(k) + 1;
    box["hierarchy"] = 0;
    box["isInGroup"] = false;
    box["labelType"] = "object";
    box["attributes"] = nlohmann::json::object();
    box["segments"] = {{"obbAligned", obb}};
    data.push_back(box);
  }
  nlohmann::json ann;
  ann["data"] = data;
  ann["stats"] = {{"numObjects", room.objects.size()}, {"numPeople", room.people.size()}};
  ann["comment"] = "synthetic scene (mmism synth)";
  ann["confirm"] = true;
  ann["skipped"] = false;
  ann["video_id"] = id;
  return ann;
}

std::string traj_line(const std::string& ts, const synth::Camera& cam) {
  // .traj holds world->camera: R_wc = R_cw^T, t_wc = -R_wc c, rotation as angle-axis.
  const Eigen::Matrix3d R_wc = cam.R.transpose();
  const V3 t_wc = -R_wc * cam.c;
  const Eigen::AngleAxisd aa(R_wc);
  const V3 w = aa.angle() * aa.axis();
  std::string line = ts;
  for (int k = 0; k < 3; ++k) line += " " + fmt("%.9f", w[k]);
  for (int k = 0; k < 3; ++k) line += " " + fmt("%.9f", t_wc[k]);
  return line + "\n";
}

std::vector<uint16_t> exact_depth_mm(const std::vector<double>& depth) {
  std::vector<uint16_t> mm(depth.size());
  for (size_t i = 0; i < depth.size(); ++i) {
    const double v = std::round(depth[i] * 1000.0);
    mm[i] = std::isfinite(v) && v > 0 && v <= 65535 ? static_cast<uint16_t>(v) : 0;
  }
  return mm;
}

}  // namespace

std::vector<SynthScene> write_synthetic_scenes(const std::string& out_dir, const SynthOptions& opt) {
  if (opt.scenes < 0 || opt.frames < 1)
    throw std::runtime_error("synth: need scenes >= 0 and frames >= 1");
  if (opt.min_people < 0 || opt.max_people < opt.min_people || opt.max_people > 3)
    throw std::runtime_error("synth: need 0 <= min_people <= max_people <= 3");
  synth::LayoutOptions layout;
  layout.min_people = opt.min_people;
  layout.max_people = opt.max_people;
  std::vector<SynthScene> result;
  for (int s = 0; s < opt.scenes; ++s) {
    const std::string id = std::to_string(opt.first_video_id + s);
    // One generator per scene, so scene k is the same whatever the scene count.
    synth::Rng rng(static_cast<uint32_t>(opt.seed) * 2654435761U + static_cast<uint32_t>(s) * 40503U + 1U);
    const synth::Room room = synth::make_room(rng, layout);

    const fs::path dir = fs::path(out_dir) / id;
    const fs::path fdir = dir / (id + "_frames");
    for (const char* sub : {"lowres_wide", "lowres_depth", "confidence", "lowres_wide_intrinsics",
                            "seg_teacher", "gt_depth"})
      create_dirs(fdir / sub);

    std::string traj;
    nlohmann::json images = nlohmann::json::array(), people = nlohmann::json::array();
    int next_person_id = 1;
    for (int i = 0; i < opt.frames; ++i) {
      const std::string ts = format_timestamp_ms(1000000LL + 100LL * i);  // 1000.000, 1000.100, ...
      const synth::Camera cam = synth::camera_pose(room, i, opt.frames);
      synth::Rng frame_rng(rng.bits());
      const synth::RenderedFrame im = synth::render(room, cam, frame_rng);
      const std::string name = id + "_" + ts;
      const int W = synth::kW, H = synth::kH;
      write_png_atomic((fdir / "lowres_wide" / (name + ".png")).string(), W, H, 3, 8, im.rgb.data());
      write_png_atomic((fdir / "lowres_depth" / (name + ".png")).string(), W, H, 1, 16, im.lidar_mm.data());
      write_png_atomic((fdir / "gt_depth" / (name + ".png")).string(), W, H, 1, 16,
                       exact_depth_mm(im.depth).data());
      write_png_atomic((fdir / "confidence" / (name + ".png")).string(), W, H, 1, 8, im.conf.data());
      write_png_atomic((fdir / "seg_teacher" / (name + ".png")).string(), W, H, 1, 8, im.labels.data());
      write_text_atomic((fdir / "lowres_wide_intrinsics" / (name + ".pincam")).string(),
                        "256 192 212 212 127.5 95.5\n");
      traj += traj_line(ts, cam);
      images.push_back({{"id", i + 1}, {"file_name", "lowres_wide/" + name + ".png"}, {"width", W}, {"height", H}});
      for (auto& a : synth::person_annotations(room, cam, im, i + 1, &next_person_id)) people.push_back(a);
    }
    write_text_atomic((fdir / "lowres_wide.traj").string(), traj);
    nlohmann::json coco;
    coco["images"] = images;
    coco["annotations"] = people;
    coco["categories"] = {synth::coco_person_category()};
    write_text_atomic((fdir / "person_keypoints.json").string(), coco.dump(1) + "\n");
    write_text_atomic((dir / (id + "_3dod_annotation.json")).string(), annotation_json(id, room).dump(1) + "\n");
    if (opt.mesh) write_text_atomic((dir / (id + "_3dod_mesh.ply")).string(), synth::room_mesh_ply(room));

    SynthScene info;
    info.video_id = id;
    info.dir = dir.string();
    info.frames = opt.frames;
    info.boxes = static_cast<int>(room.objects.size());
    info.people = static_cast<int>(room.people.size());
    result.push_back(info);
  }
  return result;
}

}  // namespace mmism::io
