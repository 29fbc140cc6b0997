// Scene layout of the synthetic rooms: room size and surfaces, lighting, furniture placement
// (footprints never overlap), 0-3 people, and the camera path (pan, dolly or slide).
#include <algorithm>
#include <cmath>

#include "src/io/synth_scene.h"

namespace mmism::io::synth {
namespace {

struct Disc {
  double x, y, r;
};

class Floorplan {
 public:
  explicit Floorplan(const Room& room) : room_(room) {}
  // Inside the room, clear of the camera path, in the camera's field of view, not overlapping.
  bool fits(double x, double y, double r) const {
    if (x < r + 0.05 || x > room_.lx - r - 0.05 || y > room_.ly - r - 0.05) return false;
    if (y < room_.cam_y + 1.3 + r) return false;
    if (std::fabs(std::atan2(x - room_.cam_x, y - room_.cam_y)) > 42.0 * kPi / 180.0) return false;
    for (const auto& d : taken_)
      if (std::hypot(x - d.x, y - d.y) < r + d.r + 0.1) return false;
    return true;
  }
  // A random free spot for a footprint of radius r (200 tries), taken on success.
  bool place(Rng& rng, double r, double* x, double* y) {
    for (int attempt = 0; attempt < 200; ++attempt) {
      const double px = rng.uniform(0, room_.lx), py = rng.uniform(0, room_.ly);
      if (!fits(px, py, r)) continue;
      taken_.push_back({px, py, r});
      *x = px;
      *y = py;
      return true;
    }
    return false;
  }

 private:
  const Room& room_;
  std::vector<Disc> taken_;
};

}  // namespace

Room make_room(Rng& rng, const LayoutOptions& opt) {
  Room room;
  room.lx = rng.uniform(4.2, 7.0);
  room.ly = rng.uniform(5.0, 8.0);
  room.h = rng.uniform(2.4, 3.0);
  room.salt = rng.bits();
  for (auto& c : room.wall_colour)
    c = V3(rng.uniform(150, 240), rng.uniform(150, 240), rng.uniform(140, 230));
  room.floor_colour = V3(165, 122, 80) * rng.uniform(0.6, 1.25);
  room.plank = rng.uniform(0.12, 0.25);
  room.light.position = V3(rng.uniform(0.25, 0.75) * room.lx, rng.uniform(0.3, 0.8) * room.ly, room.h - 0.2);
  room.light.ambient = rng.uniform(0.25, 0.4);
  room.light.strength = rng.uniform(0.55, 0.8);
  room.light.tint = V3(1.0, rng.uniform(0.92, 1.0), rng.uniform(0.8, 1.05));
  room.cam_x = room.lx / 2 + rng.uniform(-0.3, 0.3);
  room.cam_y = 0.5;
  room.cam_z = 1.4;  // a phone held at chest height (the scene reader tests rely on it)
  room.pitch = rng.uniform(0.12, 0.3);
  room.base_yaw = kPi / 2 + rng.uniform(-0.1, 0.1);
  room.path = static_cast<CameraPath>(rng.below(3));

  // Class choice: a shuffled list of the 17 classes, the first 6..8 that fit get placed.
  int order[17];
  for (int i = 0; i < 17; ++i) order[i] = i;
  for (int i = 16; i > 0; --i) std::swap(order[i], order[rng.below(i + 1)]);
  const int wanted = 6 + rng.below(3);
  Floorplan plan(room);
  for (int k = 0; k < 17 && static_cast<int>(room.objects.size()) < wanted; ++k) {
    const ClassInfo& ci = class_info(order[k]);
    Object o;
    o.cls = order[k];
    o.half = 0.5 * V3(ci.dx * rng.uniform(0.85, 1.15), ci.dy * rng.uniform(0.85, 1.15),
                      ci.dz * rng.uniform(0.9, 1.1));
    const double yaw = rng.uniform(-kPi, kPi);
    double x, y;
    if (!plan.place(rng, std::hypot(o.half.x(), o.half.y()), &x, &y)) continue;
    o.centre = V3(x, y, o.half.z());  // on the floor
    const double c = std::cos(yaw), s = std::sin(yaw);
    o.A << c, s, 0, -s, c, 0, 0, 0, 1;
    const V3 colour = V3(ci.r, ci.g, ci.b) * rng.uniform(0.85, 1.15);
    const Texture tex = static_cast<Texture>(rng.below(5));
    add_furniture_parts(o, static_cast<int>(room.objects.size()), colour, tex, &room.parts);
    room.objects.push_back(o);
  }

  // People (not an annotated 3D class; COCO keypoints and the teacher's "person").
  const int people = opt.min_people + rng.below(opt.max_people - opt.min_people + 1);
  for (int p = 0; p < people; ++p) {
    double x, y;
    if (!plan.place(rng, 0.4, &x, &y)) break;
    const double to_camera = std::atan2(room.cam_y - y, room.cam_x - x);
    const double yaw = rng.uniform() < 0.65 ? to_camera + rng.uniform(-1.0, 1.0) : rng.uniform(-kPi, kPi);
    const auto kind = static_cast<PoseKind>(rng.below(4));
    const int owner = kOwnerPerson + static_cast<int>(room.people.size());
    room.people.push_back(add_person(rng, x, y, yaw, kind, owner, &room.limbs));
  }
  return room;
}

Camera camera_pose(const Room& room, int i, int frames) {
  const double phase = frames > 1 ? static_cast<double>(i) / (frames - 1) : 0.5;
  const double s = 2 * phase - 1;  // -1 .. 1
  double yaw = room.base_yaw;
  V3 c(room.cam_x, room.cam_y, room.cam_z);
  switch (room.path) {
    case CameraPath::kPan:
      yaw += 25.0 * kPi / 180.0 * s;
      c += V3(0.3 * (phase - 0.5), 0.1 * std::sin(kPi * phase), 0);
      break;
    case CameraPath::kDolly:
      yaw += 8.0 * kPi / 180.0 * std::sin(kPi * s);
      c += 0.6 * phase * V3(std::cos(room.base_yaw), std::sin(room.base_yaw), 0);
      break;
    case CameraPath::kSlide:
      yaw -= 10.0 * kPi / 180.0 * s;  // turning towards the room's middle while sliding
      c += V3(0.6 * s, 0, 0);
      break;
  }
  const double roll = 0.03 * std::sin(2 * kPi * phase);
  const V3 f(std::cos(yaw) * std::cos(room.pitch), std::sin(yaw) * std::cos(room.pitch), -std::sin(room.pitch));
  const V3 r0 = f.cross(V3(0, 0, 1)).normalized();
  const V3 d0 = f.cross(r0);
  Camera cam;
  cam.R.col(0) = std::cos(roll) * r0 + std::sin(roll) * d0;
  cam.R.col(1) = -std::sin(roll) * r0 + std::cos(roll) * d0;
  cam.R.col(2) = f;
  cam.c = c;
  return cam;
}

}  // namespace mmism::io::synth
