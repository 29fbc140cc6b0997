// The synthetic scenes' ray caster: exact depth, RGB with procedural textures and one point
// light, ADE20K teacher labels and surface owners per pixel, then the LiDAR-like sensor.
#include <algorithm>
#include <cmath>
#include <limits>

#include "src/io/synth.h"
#include "src/io/synth_scene.h"

namespace mmism::io::synth {

double Rng::uniform() {
  const uint64_t a = static_cast<uint32_t>(g_()) >> 5, b = static_cast<uint32_t>(g_()) >> 6;
  return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) / 9007199254740992.0;
}

double Rng::normal() {  // the pair's second value is kept for the next call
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

namespace {
uint32_t mix(uint32_t h) {  // integer hash (lowbias32)
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}
}  // namespace

double hash01(long long a, long long b, long long c, uint32_t salt) {
  uint32_t h = mix(salt ^ 0x9e3779b9U);
  h = mix(h ^ static_cast<uint32_t>(a));
  h = mix(h ^ static_cast<uint32_t>(b));
  h = mix(h ^ static_cast<uint32_t>(c));
  return (h >> 8) * (1.0 / 16777216.0);
}

namespace {

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  V3 normal;
  V3 colour;
  int label = kAdeWall;
  int owner = kOwnerRoom;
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
  h->owner = kOwnerRoom;
  const V3 p = o + best * d;
  if (axis == 2 && !high) {  // floor: planks along x with per-plank tone and fine grain
    const double w = room.plank;
    const long long plank = static_cast<long long>(std::floor(p.y() / w));
    const double tone = 0.8 + 0.2 * hash01(plank, 7, 0, room.salt);
    const double grain = 0.94 + 0.06 * std::sin(p.x() * 37.0 + 11.0 * hash01(plank, 3, 1, room.salt));
    const bool seam = std::fabs(p.y() / w - std::round(p.y() / w)) < 0.03;
    h->colour = room.floor_colour * tone * grain * (seam ? 0.7 : 1.0);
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

double texture_factor(Texture tex, const V3& pl, int owner, uint32_t salt) {
  const long long cx = static_cast<long long>(std::floor(pl.x() / 0.1));
  const long long cy = static_cast<long long>(std::floor(pl.y() / 0.1));
  const long long cz = static_cast<long long>(std::floor(pl.z() / 0.1));
  const double speckle = 0.95 + 0.05 * hash01(cx * 3 + cz, cy, owner, salt);
  switch (tex) {
    case Texture::kChecker: return (((cx + cy + cz) & 1) ? 1.0 : 0.84) * speckle;
    case Texture::kWood: return (0.88 + 0.12 * std::sin(pl.x() * 41.0 + 6.0 * std::sin(pl.y() * 9.0))) * speckle;
    case Texture::kFabric: {
      const long long fx = static_cast<long long>(std::floor(pl.x() / 0.012));
      const long long fy = static_cast<long long>(std::floor((pl.y() + pl.z()) / 0.012));
      return 0.9 + 0.1 * hash01(fx, fy, owner, salt);
    }
    case Texture::kStripes: return (std::fmod(std::fabs(pl.z()) / 0.06, 2.0) < 1.0 ? 1.0 : 0.78) * speckle;
    case Texture::kPlain: break;
  }
  return speckle;
}

void hit_part(const Part& pt, uint32_t salt, const V3& o, const V3& d, Hit* h) {
  const V3 ol = pt.A * (o - pt.centre), dl = pt.A * d;
  double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
  int axis = -1;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(dl[k]) < 1e-12) {
      if (std::fabs(ol[k]) > pt.half[k]) return;
      continue;
    }
    double t0 = (-pt.half[k] - ol[k]) / dl[k], t1 = (pt.half[k] - ol[k]) / dl[k];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > tmin) {
      tmin = t0;
      axis = k;
    }
    tmax = std::min(tmax, t1);
  }
  if (axis < 0 || tmin > tmax || tmin <= 1e-6 || tmin >= h->t) return;
  h->t = tmin;
  h->normal = (dl[axis] > 0 ? -1.0 : 1.0) * pt.A.row(axis).transpose();
  const V3 pl = ol + tmin * dl;
  int near_edges = 0;  // a darker band along the edges
  for (int k = 0; k < 3; ++k) near_edges += pt.half[k] - std::fabs(pl[k]) < 0.015;
  h->colour = pt.colour * texture_factor(pt.texture, pl, pt.owner, salt) * (near_edges >= 2 ? 0.6 : 1.0);
  h->label = pt.label;
  h->owner = pt.owner;
}

void hit_capsule(const Capsule& c, const V3& o, const V3& d, Hit* h) {
  // Nearest intersection of the ray with the cylinder part, else with the end spheres.
  const V3 ba = c.b - c.a, oa = o - c.a;
  const double baba = ba.squaredNorm(), bard = ba.dot(d), baoa = ba.dot(oa);
  const double rdoa = d.dot(oa), oaoa = oa.squaredNorm(), dd = d.squaredNorm();
  double t = std::numeric_limits<double>::infinity();
  V3 n = V3::Zero();
  if (baba > 1e-12) {
    const double a = baba * dd - bard * bard;
    const double b = baba * rdoa - baoa * bard;
    const double cc = baba * oaoa - baoa * baoa - c.r * c.r * baba;
    const double disc = b * b - a * cc;
    if (a > 1e-12 && disc >= 0) {
      const double tc = (-b - std::sqrt(disc)) / a;
      const double y = baoa + tc * bard;
      if (tc > 1e-6 && y > 0 && y < baba) {
        t = tc;
        const V3 p = oa + tc * d;
        n = (p - ba * (y / baba)) / c.r;
      }
    }
  }
  for (const V3* end : {&c.a, &c.b}) {
    const V3 oc = o - *end;
    const double b = oc.dot(d), cc = oc.squaredNorm() - c.r * c.r;
    const double disc = b * b - dd * cc;
    if (disc < 0) continue;
    const double ts = (-b - std::sqrt(disc)) / dd;
    if (ts > 1e-6 && ts < t) {
      t = ts;
      n = (oc + ts * d) / c.r;
    }
  }
  if (!(t < h->t)) return;
  h->t = t;
  h->normal = n;
  h->colour = c.colour;
  h->label = kAdePerson;
  h->owner = c.owner;
}

}  // namespace

RenderedFrame render(const Room& room, const Camera& cam, Rng& rng) {
  const size_t n = static_cast<size_t>(kW) * kH;
  RenderedFrame im;
  im.rgb.resize(n * 3);
  im.labels.resize(n);
  im.owner.resize(n);
  im.depth.resize(n);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      // pixel centres at integer coordinates (docs/model.md §0); camera z = ray parameter t
      const V3 dir = cam.R * V3((u - kCx) / kFx, (v - kCy) / kFy, 1.0);
      Hit h;
      hit_room(room, cam.c, dir, &h);
      for (const auto& p : room.parts) hit_part(p, room.salt, cam.c, dir, &h);
      for (const auto& c : room.limbs) hit_capsule(c, cam.c, dir, &h);
      const size_t i = static_cast<size_t>(v) * kW + u;
      im.depth[i] = h.t;
      im.labels[i] = static_cast<uint8_t>(h.label);
      im.owner[i] = h.owner;
      const V3 p = cam.c + h.t * dir;
      const V3 l = (room.light.position - p).normalized();
      const double shade = room.light.ambient + room.light.strength * std::max(0.0, h.normal.dot(l));
      for (int k = 0; k < 3; ++k) {
        const double val = h.colour[k] * room.light.tint[k] * shade + 2.0 * rng.normal();  // sensor noise
        im.rgb[i * 3 + k] = static_cast<uint8_t>(std::clamp(std::lround(val), 0L, 255L));
      }
    }
  }
  // LiDAR-like depth: noise growing with distance, random drop-outs, unreliable edges.
  im.lidar_mm.resize(n);
  im.conf.resize(n);
  const auto& z = im.depth;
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
      im.lidar_mm[i] = drop ? 0 : static_cast<uint16_t>(std::lround(noisy * 1000.0));
      im.conf[i] = drop ? 0 : (edge || z[i] > 4.0) ? 1 : 2;
    }
  }
  return im;
}

}  // namespace mmism::io::synth
