// Relative pose error of an ego-motion trajectory against the ground truth, per consecutive
// frame pair: E = (G_i⁻¹ G_j)⁻¹ (P_i⁻¹ P_j) for camera->world poses G (truth) and P
// (prediction); translation error |t(E)| in metres, rotation error angle(R(E)) in degrees.
// The identity baseline (no motion predicted) is scored on the same pairs: its error is the
// true relative motion itself. Invariant to where the predicted trajectory is anchored.
#pragma once
#include <array>
#include <vector>

namespace mmism::eval {

using Pose4 = std::array<double, 16>;  // row-major camera->world

struct RpeAccumulator {
  void add(const Pose4& gt_i, const Pose4& gt_j, const Pose4& pred_i, const Pose4& pred_j);
  int pairs = 0;
  double sum_trans = 0, sum_rot_deg = 0;                  // the prediction
  double sum_identity_trans = 0, sum_identity_rot_deg = 0;  // the identity baseline
  double mean_trans() const { return pairs ? sum_trans / pairs : 0; }
  double mean_rot_deg() const { return pairs ? sum_rot_deg / pairs : 0; }
  double identity_trans() const { return pairs ? sum_identity_trans / pairs : 0; }
  double identity_rot_deg() const { return pairs ? sum_identity_rot_deg / pairs : 0; }
};

}  // namespace mmism::eval
