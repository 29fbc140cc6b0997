// Articulated people: a skeleton of the 17 COCO keypoints posed by joint angles (standing,
// walking, sitting, arms raised), fleshed out with capsules (torso, neck, head, upper and lower
// arms, hands, thighs, shins, feet). Proportions as fractions of the body height.
#include <algorithm>
#include <cmath>

#include "src/io/synth_scene.h"

namespace mmism::io::synth {
namespace {

constexpr double kDeg = kPi / 180.0;

enum Kp {
  kNose, kLEye, kREye, kLEar, kREar, kLShoulder, kRShoulder, kLElbow, kRElbow, kLWrist, kRWrist,
  kLHip, kRHip, kLKnee, kRKnee, kLAnkle, kRAnkle
};

struct LimbAngles {  // one arm or leg
  double flex = 0;   // swing forward from hanging down (rad)
  double abduct = 0; // swing outwards
  double bend = 0;   // elbow (forwards) or knee (backwards)
};

struct Pose {
  LimbAngles arm[2], leg[2];  // [0] left, [1] right
};

Pose random_pose(Rng& rng, PoseKind kind) {
  Pose p;
  for (int s = 0; s < 2; ++s) {
    p.leg[s] = {rng.uniform(-5, 5) * kDeg, rng.uniform(0, 6) * kDeg, rng.uniform(0, 6) * kDeg};
    p.arm[s] = {rng.uniform(-10, 15) * kDeg, rng.uniform(5, 15) * kDeg, rng.uniform(5, 30) * kDeg};
  }
  switch (kind) {
    case PoseKind::kWalking: {
      const double swing = rng.uniform(15, 30) * kDeg;
      const int lead = rng.below(2);
      p.leg[lead].flex = swing;
      p.leg[lead].bend = rng.uniform(5, 15) * kDeg;
      p.leg[1 - lead].flex = -0.8 * swing;
      p.leg[1 - lead].bend = rng.uniform(20, 40) * kDeg;
      p.arm[lead].flex = -swing;
      p.arm[1 - lead].flex = swing;
      for (auto& a : p.arm) a.bend = rng.uniform(20, 40) * kDeg;
      break;
    }
    case PoseKind::kSitting:
      for (auto& l : p.leg) l = {rng.uniform(80, 95) * kDeg, rng.uniform(3, 12) * kDeg, rng.uniform(80, 100) * kDeg};
      for (auto& a : p.arm) a = {rng.uniform(20, 50) * kDeg, rng.uniform(5, 15) * kDeg, rng.uniform(40, 70) * kDeg};
      break;
    case PoseKind::kArmsRaised:
      for (auto& a : p.arm) a = {rng.uniform(140, 175) * kDeg, rng.uniform(10, 40) * kDeg, rng.uniform(0, 30) * kDeg};
      if (rng.uniform() < 0.4) p.arm[rng.below(2)] = {rng.uniform(-5, 10) * kDeg, 0.15, 0.3};  // one arm
      break;
    case PoseKind::kStanding:
      break;
  }
  return p;
}

// Direction of a limb segment: `flex` forward from straight down, `abduct` towards `out`.
V3 limb_dir(double flex, double abduct, const V3& fwd, const V3& out) {
  const V3 down(0, 0, -1);
  return std::cos(abduct) * (std::cos(flex) * down + std::sin(flex) * fwd) + std::sin(abduct) * out;
}

}  // namespace

Figure add_person(Rng& rng, double x, double y, double yaw, PoseKind kind, int owner,
                  std::vector<Capsule>* limbs) {
  const double H = rng.uniform(1.55, 1.9);
  const V3 up(0, 0, 1), fwd(std::cos(yaw), std::sin(yaw), 0), left(-std::sin(yaw), std::cos(yaw), 0);
  const Pose pose = random_pose(rng, kind);
  const V3 skin = V3(225, 185, 150) * rng.uniform(0.55, 1.05);
  const V3 shirt(rng.uniform(40, 220), rng.uniform(40, 220), rng.uniform(40, 220));
  const V3 trousers = V3(rng.uniform(30, 90), rng.uniform(30, 90), rng.uniform(40, 120));

  // Skeleton with the pelvis at height 0, lifted afterwards so the lower ankle is on the floor.
  Figure f;
  auto& k = f.keypoints;
  const double thigh = 0.245 * H, shin = 0.25 * H, upper_arm = 0.19 * H, forearm = 0.16 * H;
  const V3 pelvis(x, y, 0);
  const V3 neck_base = pelvis + 0.29 * H * up;
  for (int s = 0; s < 2; ++s) {
    const V3 out = s == 0 ? left : V3(-left);
    const LimbAngles& lg = pose.leg[s];
    const int hip = s ? kRHip : kLHip, knee = s ? kRKnee : kLKnee, ankle = s ? kRAnkle : kLAnkle;
    k[hip] = pelvis + 0.055 * H * out;
    k[knee] = k[hip] + thigh * limb_dir(lg.flex, lg.abduct, fwd, out);
    k[ankle] = k[knee] + shin * limb_dir(lg.flex - lg.bend, lg.abduct, fwd, out);
    const LimbAngles& am = pose.arm[s];
    const int sh = s ? kRShoulder : kLShoulder, el = s ? kRElbow : kLElbow, wr = s ? kRWrist : kLWrist;
    k[sh] = neck_base + 0.11 * H * out;
    k[el] = k[sh] + upper_arm * limb_dir(am.flex, am.abduct, fwd, out);
    k[wr] = k[el] + forearm * limb_dir(am.flex + am.bend, am.abduct, fwd, out);
  }
  const double head_r = 0.065 * H;
  V3 head = neck_base + 0.12 * H * up;
  k[kNose] = head + head_r * fwd;
  k[kLEye] = head + head_r * (0.85 * fwd + 0.35 * left + 0.25 * up).normalized();
  k[kREye] = head + head_r * (0.85 * fwd - 0.35 * left + 0.25 * up).normalized();
  k[kLEar] = head + head_r * (left - 0.15 * fwd).normalized();
  k[kREar] = head + head_r * (-left - 0.15 * fwd).normalized();
  const double lift = 0.035 * H - std::min(k[kLAnkle].z(), k[kRAnkle].z());
  for (auto& p : k) p.z() += lift;
  head.z() += lift;
  const V3 pel = pelvis + lift * up, neck = neck_base + lift * up;

  // Flesh: capsules along the bones.
  auto add = [&](const V3& a, const V3& b, double r, const V3& colour) {
    limbs->push_back({a, b, r, colour, owner});
  };
  const double torso_r = 0.06 * H;
  for (int s = 0; s < 2; ++s) {
    const V3 out = s == 0 ? left : V3(-left);
    add(pel + 0.05 * H * out + 0.02 * H * up, neck + 0.06 * H * out, torso_r, shirt);
    const int sh = s ? kRShoulder : kLShoulder, el = s ? kRElbow : kLElbow, wr = s ? kRWrist : kLWrist;
    add(k[sh], k[el], 0.028 * H, shirt);
    add(k[el], k[wr], 0.024 * H, skin);
    const V3 hand_dir = (k[wr] - k[el]).normalized();
    add(k[wr] + 0.035 * H * hand_dir, k[wr] + 0.035 * H * hand_dir, 0.026 * H, skin);
    const int hip = s ? kRHip : kLHip, knee = s ? kRKnee : kLKnee, ankle = s ? kRAnkle : kLAnkle;
    add(k[hip], k[knee], 0.045 * H, trousers);
    add(k[knee], k[ankle], 0.035 * H, trousers);
    add(k[ankle], k[ankle] + 0.1 * H * fwd, 0.025 * H, V3(35, 30, 30));  // foot
  }
  add(neck, head, 0.03 * H, skin);
  add(head, head, head_r, skin);

  // How far in front of a keypoint its own limb's surface may lie (visibility test).
  const double face = 0.35 * head_r, margin = 0.03;
  const double slack[17] = {face, face, face, face, face, torso_r + margin, torso_r + margin,
                            0.028 * H + margin, 0.028 * H + margin, 0.026 * H + margin,
                            0.026 * H + margin, torso_r + margin, torso_r + margin,
                            0.045 * H + margin, 0.045 * H + margin, 0.035 * H + margin,
                            0.035 * H + margin};
  std::copy(slack, slack + 17, f.slack.begin());
  return f;
}

}  // namespace mmism::io::synth
