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

namespace mmism::io {
namespace fs = std::filesystem;
namespace {
constexpr double kPi = 3.14159265358979323846;
}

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

struct ClassInfo {
  const char* name;
  double dx, dy, dz;  // docs/model.md §8 mean sizes
  int ade;            // ADE20K-150 index (0-based objectInfo150 order)
  double r, g, b;     // base colour
};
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

int ade20k_index_of_det_class(const std::string& label) {
  for (const auto& c : kClasses)
    if (label == c.name) return c.ade;
  return -1;
}

// ---- random numbers (portable: mt19937's output is fixed by the standard, the transforms here) --

namespace {

class Rng {
 public:
  explicit Rng(uint32_t seed) : g_(seed) {}
  double uniform() {  // [0, 1), 53 bits
    const uint64_t a = static_cast<uint32_t>(g_()) >> 5, b = static_cast<uint32_t>(g_()) >> 6;
    return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0;
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {  // Box-Muller; the pair's second value is kept for the next call
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform(), u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * kPi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }

 private:
  std::mt19937 g_;
  double spare_ = 0;
  bool has_spare_ = false;
};

uint32_t mix(uint32_t h) {  // integer hash (lowbias32)
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}
double hash01(long long a, long long b, long long c, uint32_t salt) {
  uint32_t h = mix(salt ^ 0x9e3779b9U);
  h = mix(h ^ static_cast<uint32_t>(a));
  h = mix(h ^ static_cast<uint32_t>(b));
  h = mix(h ^ static_cast<uint32_t>(c));
  return (h >> 8) * (1.0 / 16777216.0);
}

// ---- scene layout --------------------------------------------------------------------------------

using V3 = Eigen::Vector3d;

struct Object {
  int cls = 0;
  V3 centre;
  V3 half;            // half lengths along the box axes
  Eigen::Matrix3d A;  // rows = box axes in world
  V3 colour;
};

struct Person {
  double x = 0, y = 0, radius = 0.2, body_top = 1.45, head_z = 1.6, head_r = 0.13;
  V3 shirt;
};

struct Room {
  double lx = 5, ly = 5, h = 2.6;
  V3 wall_colour[4];
  std::vector<Object> objects;
  std::vector<Person> people;
  double cam_x = 2.5, cam_y = 0.5, base_yaw = kPi / 2;
  uint32_t salt = 0;
};

constexpr int kW = 256, kH = 192;
constexpr double kFx = 212.0, kFy = 212.0, kCx = 127.5, kCy = 95.5;
constexpr double kPanAmplitude = 25.0 * kPi / 180.0;
constexpr double kPitchDown = 0.2;  // rad, so the floor and the furniture are in view
constexpr double kCamHeight = 1.4;

Room make_room(Rng& rng) {
  Room room;
  room.lx = rng.uniform(4.8, 6.0);
  room.ly = rng.uniform(5.2, 6.5);
  room.h = rng.uniform(2.5, 2.8);
  room.salt = static_cast<uint32_t>(rng.uniform() * 4294967295.0);
  for (auto& c : room.wall_colour)
    c = V3(rng.uniform(175, 235), rng.uniform(175, 235), rng.uniform(165, 225));
  room.cam_x = room.lx / 2 + rng.uniform(-0.3, 0.3);
  room.cam_y = 0.5;
  room.base_yaw = kPi / 2 + rng.uniform(-0.1, 0.1);

  // Class choice: a shuffled list of the 17 classes, the first 6..8 that fit get placed.
  int order[17];
  for (int i = 0; i < 17; ++i) order[i] = i;
  for (int i = 16; i > 0; --i) std::swap(order[i], order[rng.below(i + 1)]);
  const int wanted = 6 + rng.below(3);
  struct Disc { double x, y, r; };
  std::vector<Disc> taken;
  auto fits = [&](double x, double y, double r) {
    // keep clear of the camera path, inside the room, in the camera's panning field of view
    if (x < r + 0.05 || x > room.lx - r - 0.05 || y > room.ly - r - 0.05) return false;
    if (y < room.cam_y + 1.0 + r) return false;
    if (std::fabs(std::atan2(x - room.cam_x, y - room.cam_y)) > 45.0 * kPi / 180.0) return false;
    for (const auto& d : taken)
      if (std::hypot(x - d.x, y - d.y) < r + d.r + 0.1) return false;  // footprints never overlap
    return true;
  };
  for (int k = 0; k < 17 && static_cast<int>(room.objects.size()) < wanted; ++k) {
    const ClassInfo& ci = kClasses[order[k]];
    Object o;
    o.cls = order[k];
    o.half = 0.5 * V3(ci.dx * rng.uniform(0.85, 1.15), ci.dy * rng.uniform(0.85, 1.15),
                      ci.dz * rng.uniform(0.9, 1.1));
    const double yaw = rng.uniform(-kPi, kPi);
    const double r = std::hypot(o.half.x(), o.half.y());
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      const double x = rng.uniform(0, room.lx), y = rng.uniform(0, room.ly);
      if (!fits(x, y, r)) continue;
      o.centre = V3(x, y, o.half.z());  // on the floor
      const double c = std::cos(yaw), s = std::sin(yaw);
      o.A << c, s, 0, -s, c, 0, 0, 0, 1;
      const double j = rng.uniform(0.85, 1.15);
      o.colour = V3(ci.r, ci.g, ci.b) * j;
      taken.push_back({x, y, r});
      placed = true;
    }
    if (placed) room.objects.push_back(o);
  }
  // One standing person (not an annotated class; gives the teacher labels a "person").
  Person p;
  p.shirt = V3(rng.uniform(40, 220), rng.uniform(40, 220), rng.uniform(40, 220));
  for (int attempt = 0; attempt < 200; ++attempt) {
    const double x = rng.uniform(0, room.lx), y = rng.uniform(0, room.ly);
    if (!fits(x, y, p.radius) || std::hypot(x - room.cam_x, y - room.cam_y) < 1.8) continue;
    p.x = x;
    p.y = y;
    taken.push_back({x, y, p.radius});
    room.people.push_back(p);
    break;
  }
  return room;
}

// Camera->world rotation (columns: camera x right, y down, z forward in world) and centre.
void camera_pose(const Room& room, int i, int frames, Eigen::Matrix3d* R, V3* c) {
  const double phase = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0.5;
  const double yaw = room.base_yaw + kPanAmplitude * (2 * phase - 1);
  const double roll = 0.03 * std::sin(2 * kPi * phase);
  const V3 f(std::cos(yaw) * std::cos(kPitchDown), std::sin(yaw) * std::cos(kPitchDown),
             -std::sin(kPitchDown));
  const V3 r0 = f.cross(V3(0, 0, 1)).normalized();
  const V3 d0 = f.cross(r0);
  const V3 r = std::cos(roll) * r0 + std::sin(roll) * d0;
  const V3 d = -std::sin(roll) * r0 + std::cos(roll) * d0;
  R->col(0) = r;
  R->col(1) = d;
  R->col(2) = f;
  *c = V3(room.cam_x + 0.3 * (phase - 0.5), room.cam_y + 0.1 * std::sin(kPi * phase), kCamHeight);
}

// ---- ray casting ---------------------------------------------------------------------------------

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  V3 normal;
  V3 colour;
  int label = kAdeWall;
};

void hit_room(const Room& room, const V3& o, const V3& d, Hit* h) {
  const double lo[3] = {0, 0, 0}, hi[3] = {room.lx, room.ly, room.h};
  int axis = -1;
  bool high = false;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(d[k]) < 1e-12) continue;
    const double t = ((d[k] > 0 ? hi[k] : lo[k]) - o[k]) / d[k];
    if (t > 0 && t < best) {
      best = t;
      axis = k;
      high = d[k] > 0;
    }
  }
  if (axis < 0 || best >= h->t) return;
  h->t = best;
  h->normal = V3::Zero();
  h->normal[axis] = high ? -1 : 1;
  const V3 p = o + best * d;
  if (axis == 2 && !high) {  // floor: planks along x with per-plank tone and fine grain
    const long long plank = static_cast<long long>(std::floor(p.y() / 0.18));
    const double tone = 0.8 + 0.2 * hash01(plank, 7, 0, room.salt);
    const double grain = 0.94 + 0.06 * std::sin(p.x() * 37.0 + 11.0 * hash01(plank, 3, 1, room.salt));
    const bool seam = std::fabs(p.y() / 0.18 - std::round(p.y() / 0.18)) < 0.03;
    h->colour = V3(165, 122, 80) * tone * grain * (seam ? 0.7 : 1.0);
    h->label = kAdeFloor;
  } else if (axis == 2) {
    h->colour = V3(236, 236, 232);
    h->label = kAdeCeiling;
  } else {  // walls: mottled paint
    const int wall = axis * 2 + (high ? 1 : 0);
    const double u = axis == 0 ? p.y() : p.x();
    const double n = hash01(static_cast<long long>(std::floor(u * 12)),
                            static_cast<long long>(std::floor(p.z() * 12)), wall, room.salt);
    h->colour = room.wall_colour[wall] * (0.92 + 0.08 * n);
    h->label = kAdeWall;
  }
}

void hit_object(const Object& ob, uint32_t salt, const V3& o, const V3& d, Hit* h) {
  const V3 ol = ob.A * (o - ob.centre), dl = ob.A * d;
  double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
  int axis = -1;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(dl[k]) < 1e-12) {
      if (std::fabs(ol[k]) > ob.half[k]) return;
      continue;
    }
    double t0 = (-ob.half[k] - ol[k]) / dl[k], t1 = (ob.half[k] - ol[k]) / dl[k];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > tmin) {
      tmin = t0;
      axis = k;
    }
    tmax = std::min(tmax, t1);
  }
  if (axis < 0 || tmin > tmax || tmin <= 1e-6 || tmin >= h->t) return;
  h->t = tmin;
  h->normal = (dl[axis] > 0 ? -1.0 : 1.0) * ob.A.row(axis).transpose();
  const V3 pl = ol + tmin * dl;
  // checker texture on the box's own axes (10 cm cells) and a darker band along the edges
  const long long cx = static_cast<long long>(std::floor(pl.x() / 0.1));
  const long long cy = static_cast<long long>(std::floor(pl.y() / 0.1));
  const long long cz = static_cast<long long>(std::floor(pl.z() / 0.1));
  const double checker = ((cx + cy + cz) & 1) ? 1.0 : 0.84;
  int near_edges = 0;
  for (int k = 0; k < 3; ++k) near_edges += ob.half[k] - std::fabs(pl[k]) < 0.02;
  const double speckle = 0.95 + 0.05 * hash01(cx * 3 + cz, cy, ob.cls, salt);
  h->colour = ob.colour * checker * speckle * (near_edges >= 2 ? 0.6 : 1.0);
  h->label = kClasses[ob.cls].ade;
}

void hit_person(const Person& p, const V3& o, const V3& d, Hit* h) {
  // body: vertical cylinder 0 <= z <= body_top
  const double ox = o.x() - p.x, oy = o.y() - p.y;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-12) {
    const double b = 2 * (d.x() * ox + d.y() * oy), c = ox * ox + oy * oy - p.radius * p.radius;
    const double disc = b * b - 4 * a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      const double z = o.z() + t * d.z();
      if (t > 1e-6 && t < h->t && z >= 0 && z <= p.body_top) {
        h->t = t;
        h->normal = V3(ox + t * d.x(), oy + t * d.y(), 0) / p.radius;
        h->colour = z > 0.85 ? p.shirt : V3(45, 50, 80);  // shirt, trousers
        h->label = kAdePerson;
      }
    }
  }
  // head: sphere
  const V3 oc = o - V3(p.x, p.y, p.head_z);
  const double b = oc.dot(d), c = oc.squaredNorm() - p.head_r * p.head_r, dd = d.squaredNorm();
  const double disc = b * b - dd * c;
  if (disc >= 0) {
    const double t = (-b - std::sqrt(disc)) / dd;
    if (t > 1e-6 && t < h->t) {
      h->t = t;
      h->normal = (oc + t * d) / p.head_r;
      h->colour = V3(222, 182, 150);
      h->label = kAdePerson;
    }
  }
}

struct FrameImages {
  std::vector<uint8_t> rgb, conf, labels;
  std::vector<uint16_t> depth_mm;
};

FrameImages render(const Room& room, const Eigen::Matrix3d& R, const V3& c, Rng& rng) {
  const size_t n = static_cast<size_t>(kW) * kH;
  std::vector<double> z(n);
  FrameImages im;
  im.rgb.resize(n * 3);
  im.labels.resize(n);
  const V3 light(room.lx / 2, room.ly / 2, room.h - 0.2);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      // pixel centres at integer coordinates (docs/model.md §0); camera z = ray parameter t
      const V3 dir = R * V3((u - kCx) / kFx, (v - kCy) / kFy, 1.0);
      Hit h;
      hit_room(room, c, dir, &h);
      for (const auto& ob : room.objects) hit_object(ob, room.salt, c, dir, &h);
      for (const auto& p : room.people) hit_person(p, c, dir, &h);
      const size_t i = static_cast<size_t>(v) * kW + u;
      z[i] = h.t;
      im.labels[i] = static_cast<uint8_t>(h.label);
      const V3 p = c + h.t * dir;
      const V3 l = (light - p).normalized();
      const double shade = 0.32 + 0.68 * std::max(0.0, h.normal.dot(l));
      for (int k = 0; k < 3; ++k) {
        const double val = h.colour[k] * shade + 2.0 * rng.normal();  // sensor noise
        im.rgb[i * 3 + k] = static_cast<uint8_t>(std::clamp(std::lround(val), 0L, 255L));
      }
    }
  }
  // LiDAR-like depth: noise growing with distance, random drop-outs, unreliable edges.
  im.depth_mm.resize(n);
  im.conf.resize(n);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const size_t i = static_cast<size_t>(v) * kW + u;
      bool edge = false;
      const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      for (const auto& o : nb) {
        const int uu = u + o[0], vv = v + o[1];
        if (uu < 0 || vv < 0 || uu >= kW || vv >= kH) continue;
        if (std::fabs(z[static_cast<size_t>(vv) * kW + uu] - z[i]) > 0.08 * z[i]) edge = true;
      }
      const double noisy = z[i] + (0.002 + 0.004 * z[i]) * rng.normal();
      const double r = rng.uniform();
      const bool drop = r < 0.01 || (edge && r < 0.5) || !(noisy > 0.05 && noisy < 60.0);
      im.depth_mm[i] = drop ? 0 : static_cast<uint16_t>(std::lround(noisy * 1000.0));
      im.conf[i] = drop ? 0 : (edge || z[i] > 4.0) ? 1 : 2;
    }
  }
  return im;
}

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

}  // namespace

std::vector<SynthScene> write_synthetic_scenes(const std::string& out_dir, const SynthOptions& opt) {
  if (opt.scenes < 0 || opt.frames < 1)
    throw std::runtime_error("synth: need scenes >= 0 and frames >= 1");
  std::vector<SynthScene> result;
  for (int s = 0; s < opt.scenes; ++s) {
    const std::string id = std::to_string(opt.first_video_id + s);
    // One generator per scene, so scene k is the same whatever the scene count.
    Rng rng(static_cast<uint32_t>(opt.seed) * 2654435761U + static_cast<uint32_t>(s) * 40503U + 1U);
    const Room room = make_room(rng);

    const fs::path dir = fs::path(out_dir) / id;
    const fs::path fdir = dir / (id + "_frames");
    for (const char* sub : {"lowres_wide", "lowres_depth", "confidence", "lowres_wide_intrinsics",
                            "seg_teacher"})
      create_dirs(fdir / sub);

    std::string traj;
    for (int i = 0; i < opt.frames; ++i) {
      const std::string ts = format_timestamp_ms(1000000LL + 100LL * i);  // 1000.000, 1000.100, ...
      Eigen::Matrix3d R;
      V3 c;
      camera_pose(room, i, opt.frames, &R, &c);
      Rng frame_rng(static_cast<uint32_t>(rng.uniform() * 4294967295.0));
      const FrameImages im = render(room, R, c, frame_rng);
      const std::string name = id + "_" + ts;
      write_png_atomic((fdir / "lowres_wide" / (name + ".png")).string(), kW, kH, 3, 8, im.rgb.data());
      write_png_atomic((fdir / "lowres_depth" / (name + ".png")).string(), kW, kH, 1, 16, im.depth_mm.data());
      write_png_atomic((fdir / "confidence" / (name + ".png")).string(), kW, kH, 1, 8, im.conf.data());
      write_png_atomic((fdir / "seg_teacher" / (name + ".png")).string(), kW, kH, 1, 8, im.labels.data());
      write_text_atomic((fdir / "lowres_wide_intrinsics" / (name + ".pincam")).string(),
                        "256 192 212 212 127.5 95.5\n");
      // .traj holds world->camera: R_wc = R_cw^T, t_wc = -R_wc c, rotation as angle-axis.
      const Eigen::Matrix3d R_wc = R.transpose();
      const V3 t_wc = -R_wc * c;
      const Eigen::AngleAxisd aa(R_wc);
      const V3 w = aa.angle() * aa.axis();
      traj += ts;
      for (int k = 0; k < 3; ++k) traj += " " + fmt("%.9f", w[k]);
      for (int k = 0; k < 3; ++k) traj += " " + fmt("%.9f", t_wc[k]);
      traj += "\n";
    }
    write_text_atomic((fdir / "lowres_wide.traj").string(), traj);

    nlohmann::json data = nlohmann::json::array();
    for (size_t k = 0; k < room.objects.size(); ++k) {
      const Object& o = room.objects[k];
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
      box["segments"] = {{"obbAligned", obb}};
      data.push_back(box);
    }
    nlohmann::json ann;
    ann["data"] = data;
    ann["video_id"] = id;
    write_text_atomic((dir / (id + "_3dod_annotation.json")).string(), ann.dump(1) + "\n");

    SynthScene info;
    info.video_id = id;
    info.dir = dir.string();
    info.frames = opt.frames;
    info.boxes = static_cast<int>(room.objects.size());
    result.push_back(info);
  }
  return result;
}

}  // namespace mmism::io
