#include "src/eval/trajectory_error.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace mmism::eval {
namespace {

Eigen::Isometry3d to_iso(const Pose4& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = p[r * 4 + c];
    T.translation()[r] = p[r * 4 + 3];
  }
  return T;
}

double angle_deg(const Eigen::Matrix3d& R) {
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / 3.14159265358979323846;
}

}  // namespace

void RpeAccumulator::add(const Pose4& gt_i, const Pose4& gt_j, const Pose4& pred_i, const Pose4& pred_j) {
  const Eigen::Isometry3d g = to_iso(gt_i).inverse() * to_iso(gt_j);
  const Eigen::Isometry3d p = to_iso(pred_i).inverse() * to_iso(pred_j);
  const Eigen::Isometry3d e = g.inverse() * p;
  ++pairs;
  sum_trans += e.translation().norm();
  sum_rot_deg += angle_deg(e.linear());
  sum_identity_trans += g.translation().norm();
  sum_identity_rot_deg += angle_deg(g.linear());
}

}  // namespace mmism::eval
