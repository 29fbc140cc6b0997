// Internal to the synthetic scene generator (synth*.cpp): the portable random numbers, the scene
// description (room, furniture parts, articulated people, camera path) and the ray caster's
// output. Not part of the public interface; synth.h is.
#pragma once
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace mmism::io::synth {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;
constexpr double kPi = 3.14159265358979323846;
constexpr int kW = 256, kH = 192;
constexpr double kFx = 212.0, kFy = 212.0, kCx = 127.5, kCy = 95.5;

// Portable: mt19937's output is fixed by the standard, the transforms are written here.
class Rng {
 public:
  explicit Rng(uint32_t seed) : g_(seed) {}
  double uniform();  // [0, 1), 53 bits
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal();   // Box-Muller
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }
  uint32_t bits() { return static_cast<uint32_t>(uniform() * 4294967295.0); }

 private:
  std::mt19937 g_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// Deterministic value in [0, 1) of three integers and a salt (procedural textures).
double hash01(long long a, long long b, long long c, uint32_t salt);

enum class Texture { kPlain, kChecker, kWood, kFabric, kStripes };

// Owner of a surface: >= 0 an annotated object, kOwnerPerson + k person k, kOwnerRoom the room.
constexpr int kOwnerRoom = -1, kOwnerPerson = 1000;

// An oriented box primitive (a furniture part, or a whole object).
struct Part {
  V3 centre, half;  // half lengths along the box axes
  M3 A;             // rows = box axes in world
  V3 colour;
  Texture texture = Texture::kChecker;
  int label = 0;    // ADE20K-150 index
  int owner = 0;
};

// A capsule (segment a-b swept by radius r); a == b is a sphere. Limbs and heads of people.
struct Capsule {
  V3 a, b;
  double r = 0.05;
  V3 colour;
  int owner = kOwnerPerson;
};

// An annotated object: its class (index into the 17 ARKitScenes classes) and bounding box.
// The 17 ARKitScenes classes (synth.cpp's table): name, docs/model.md §8 mean size (m),
// ADE20K-150 index (0-based objectInfo150 order) and base colour.
struct ClassInfo {
  const char* name;
  double dx, dy, dz;
  int ade;
  double r, g, b;
};
const ClassInfo& class_info(int cls);

struct Object {
  int cls = 0;
  V3 centre, half;
  M3 A;
};

// A person: the 17 COCO keypoints in world (COCO order) and, per keypoint, how far in front of
// it the person's own surface may lie and the point still count as visible (its limb radius).
struct Figure {
  std::array<V3, 17> keypoints;
  std::array<double, 17> slack{};
};

struct Lighting {
  V3 position;
  double ambient = 0.32, strength = 0.68;
  V3 tint{1, 1, 1};
};

enum class CameraPath { kPan, kDolly, kSlide };

struct Room {
  double lx = 5, ly = 5, h = 2.6;
  V3 wall_colour[4];
  V3 floor_colour;
  double plank = 0.18;
  Lighting light;
  std::vector<Object> objects;
  std::vector<Part> parts;  // furniture parts of every object
  std::vector<Capsule> limbs;
  std::vector<Figure> people;
  double cam_x = 2.5, cam_y = 0.5, cam_z = 1.4, base_yaw = kPi / 2, pitch = 0.2;
  CameraPath path = CameraPath::kPan;
  uint32_t salt = 0;
};

struct LayoutOptions {
  int min_people = 0, max_people = 3;
};

Room make_room(Rng& rng, const LayoutOptions& opt);  // synth_layout.cpp

// synth_furniture.cpp: the parts of object `owner` (class shapes: table = top + legs, ...).
void add_furniture_parts(const Object& ob, int owner, const V3& colour, Texture texture,
                         std::vector<Part>* parts);

// synth_people.cpp: an articulated figure of a random pose standing at (x, y) facing `yaw`.
enum class PoseKind { kStanding, kWalking, kSitting, kArmsRaised };
Figure add_person(Rng& rng, double x, double y, double yaw, PoseKind pose, int owner,
                  std::vector<Capsule>* limbs);

struct Camera {
  M3 R;  // camera->world rotation: columns x right, y down, z forward
  V3 c;  // centre in world
};
Camera camera_pose(const Room& room, int i, int frames);  // synth_layout.cpp

// synth_render.cpp: the exact ray cast and the sensor simulation.
struct RenderedFrame {
  std::vector<uint8_t> rgb, labels, conf;
  std::vector<int> owner;      // per pixel
  std::vector<double> depth;   // exact camera z (m)
  std::vector<uint16_t> lidar_mm;  // noisy, with drop-outs
};
RenderedFrame render(const Room& room, const Camera& cam, Rng& noise);

// synth_keypoints.cpp: COCO person-keypoints annotations of the people seen in a frame
// (ids from *next_id on), and the COCO "person" category with its keypoint names and skeleton.
nlohmann::json person_annotations(const Room& room, const Camera& cam, const RenderedFrame& im,
                                  int image_id, int* next_id);
nlohmann::json coco_person_category();

// synth_mesh.cpp: the room as a coloured triangle mesh, ASCII PLY text.
std::string room_mesh_ply(const Room& room);

}  // namespace mmism::io::synth
