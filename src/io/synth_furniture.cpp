// Multi-part furniture: each class is a few boxes inside its annotated box (a table = top + four
// legs, a chair = seat + back + legs, a sofa = base + back + arms, ...). Every part carries the
// object's ADE20K class, so the teacher labels of a part are its object's class. Local frame:
// x = depth (front at +x), y = width, z = up, coordinates as fractions of the half lengths.
#include "src/io/synth_scene.h"

namespace mmism::io::synth {
namespace {

// Object classes in the order of synth.cpp's class table (the 17 ARKitScenes classes).
enum Cls {
  kCabinet, kFridge, kShelf, kStove, kBed, kSink, kWasher, kToilet, kBathtub, kOven,
  kDishwasher, kFireplace, kStool, kChair, kTable, kTv, kSofa
};

class PartMaker {
 public:
  PartMaker(const Object& ob, int owner, const V3& colour, Texture tex, std::vector<Part>* out)
      : ob_(ob), owner_(owner), colour_(colour), tex_(tex), out_(out) {}
  // A box spanning [x0, x1] x [y0, y1] x [z0, z1] in fractions (-1..1) of the half lengths.
  void box(double x0, double x1, double y0, double y1, double z0, double z1, double shade = 1.0,
           Texture tex = Texture::kPlain, bool own_texture = false) {
    const V3 lo(x0 * ob_.half.x(), y0 * ob_.half.y(), z0 * ob_.half.z());
    const V3 hi(x1 * ob_.half.x(), y1 * ob_.half.y(), z1 * ob_.half.z());
    Part p;
    p.half = 0.5 * (hi - lo);
    p.centre = ob_.centre + ob_.A.transpose() * (0.5 * (lo + hi));
    p.A = ob_.A;
    p.colour = colour_ * shade;
    p.texture = own_texture ? tex : tex_;
    p.label = class_info(ob_.cls).ade;
    p.owner = owner_;
    out_->push_back(p);
  }
  // Four legs of `w` (fraction of the smaller half length) from z = -1 up to `top`.
  void legs(double top, double w) {
    const double wx = w * std::min(ob_.half.x(), ob_.half.y()) / ob_.half.x();
    const double wy = w * std::min(ob_.half.x(), ob_.half.y()) / ob_.half.y();
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) {
        const double x0 = sx < 0 ? -1 : 1 - 2 * wx, y0 = sy < 0 ? -1 : 1 - 2 * wy;
        box(x0, x0 + 2 * wx, y0, y0 + 2 * wy, -1, top, 0.8);
      }
  }
  // A handle on the front face (+x).
  void handle(double y0, double y1, double z0, double z1) { box(0.9, 1, y0, y1, z0, z1, 0.45); }
  const V3& half() const { return ob_.half; }

 private:
  const Object& ob_;
  int owner_;
  V3 colour_;
  Texture tex_;
  std::vector<Part>* out_;
};

}  // namespace

void add_furniture_parts(const Object& ob, int owner, const V3& colour, Texture texture,
                         std::vector<Part>* parts) {
  PartMaker m(ob, owner, colour, texture, parts);
  switch (ob.cls) {
    case kTable:
      m.box(-1, 1, -1, 1, 1 - 2 * 0.035 / m.half().z(), 1);
      m.legs(1 - 2 * 0.035 / m.half().z(), 0.08);
      break;
    case kChair:
      m.box(-1, 1, -1, 1, -0.05, 0.05);                          // seat at half height
      m.box(-1, -0.75, -1, 1, 0.05, 1, 0.9);                     // back
      m.legs(-0.05, 0.1);
      break;
    case kStool:
      m.box(-1, 1, -1, 1, 0.8, 1);
      m.legs(0.8, 0.12);
      break;
    case kSofa:
      m.box(-1, 1, -1, 1, -1, 0.05);                             // base
      m.box(-1, -0.55, -1, 1, 0.05, 1, 0.92);                    // back
      m.box(-0.55, 1, -1, -0.8, 0.05, 0.45, 0.95);               // arms
      m.box(-0.55, 1, 0.8, 1, 0.05, 0.45, 0.95);
      break;
    case kBed:
      m.box(-1, 1, -1, 1, -1, -0.1, 0.7, Texture::kWood, true);  // frame
      m.box(-0.85, 1, -0.97, 0.97, -0.1, 0.35, 1.15, Texture::kFabric, true);  // mattress
      m.box(-1, -0.85, -1, 1, -0.1, 1, 0.7, Texture::kWood, true);              // headboard
      break;
    case kShelf:
      m.box(-1, -0.85, -1, 1, -1, 1, 0.8);                       // back
      m.box(-1, 1, -1, -0.92, -1, 1);                            // sides
      m.box(-1, 1, 0.92, 1, -1, 1);
      for (double z : {-1.0, -0.5, 0.0, 0.5, 0.94}) m.box(-0.85, 1, -0.92, 0.92, z, z + 0.06, 0.95);
      break;
    case kFireplace:
      m.box(-1, 1, -1, -0.55, -1, 0.75);                         // side pillars
      m.box(-1, 1, 0.55, 1, -1, 0.75);
      m.box(-1, 1, -1, 1, 0.75, 1, 1.1);                         // mantel
      m.box(-1, -0.3, -0.55, 0.55, -1, 0.75, 0.25, Texture::kPlain, true);  // dark opening
      break;
    case kToilet:
      m.box(-0.3, 1, -0.6, 0.6, -1, 0.1);                        // bowl
      m.box(-1, -0.3, -1, 1, -1, 1);                             // tank
      break;
    case kBathtub:
      m.box(-1, 1, -1, 1, -1, -0.6);                             // bottom and four walls
      m.box(-1, -0.85, -1, 1, -0.6, 1);
      m.box(0.85, 1, -1, 1, -0.6, 1);
      m.box(-0.85, 0.85, -1, -0.9, -0.6, 1);
      m.box(-0.85, 0.85, 0.9, 1, -0.6, 1);
      break;
    case kTv:
      m.box(-1, 1, -1, 1, -0.45, 1, 1.0, Texture::kPlain, true); // screen
      m.box(-1, 1, -0.2, 0.2, -1, -0.45, 1.6);                   // stand
      break;
    case kFridge:
      m.box(-1, 0.9, -1, 1, -1, 1);
      m.handle(0.75, 0.85, 0.1, 0.7);
      m.box(0.9, 0.95, -1, 1, -0.02, 0.02, 0.8);                 // door gap
      break;
    case kWasher:
    case kDishwasher:
    case kOven:
      m.box(-1, 0.9, -1, 1, -1, 1);
      m.handle(-0.6, 0.6, 0.6, 0.72);
      break;
    case kStove:
      m.box(-1, 1, -1, 1, -1, 0.7);
      for (double y : {-0.5, 0.5}) m.box(-0.5, 0.5, y - 0.3, y + 0.3, 0.7, 1, 0.4, Texture::kPlain, true);
      break;
    case kSink:
      m.box(-1, 1, -1, 1, -1, 0.6);
      m.box(-1, -0.7, -0.15, 0.15, 0.6, 1, 1.2, Texture::kPlain, true);  // tap
      break;
    default:  // cabinet
      m.box(-1, 0.95, -1, 1, -1, 0.9);
      m.box(-1, 1, -1, 1, 0.9, 1, 0.85);                          // top
      m.handle(-0.1, 0.1, 0.4, 0.6);
      break;
  }
}

}  // namespace mmism::io::synth
