// `.traj` reading (docs/data.md): `ts rx ry rz tx ty tz`, world->camera angle-axis (radians)
// and translation (metres), inverted to camera->world; pose lookup by timestamp.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <sstream>

#include "src/io/file_probe.h"
#include "src/io/scene.h"

namespace mmism::io {
namespace {

// tenFpsDataLoader.py matches "within 0.005 s" with a strict comparison.
constexpr double kMatchWindow = 0.005;

long long to_ms(double t) { return std::llround(t * 1000.0); }

std::array<double, 16> to_array(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  std::array<double, 16> m{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[r * 4 + c] = R(r, c);
    m[r * 4 + 3] = t(r);
  }
  m[15] = 1;
  return m;
}

// world->camera angle-axis + translation -> camera->world 4x4 (row-major).
std::array<double, 16> invert_world_to_camera(const double aa[3], const double t[3]) {
  const Eigen::Vector3d w(aa[0], aa[1], aa[2]);
  const double angle = w.stableNorm();  // finite for any finite entries (norm() overflows past 1e154)
  Eigen::Matrix3d R_wc;
  if (angle < 1e-12) {
    Eigen::Matrix3d K;
    K << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    R_wc = Eigen::Matrix3d::Identity() + K;
  } else {
    R_wc = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  }
  const Eigen::Matrix3d R_cw = R_wc.transpose();
  const Eigen::Vector3d t_cw = -R_cw * Eigen::Vector3d(t[0], t[1], t[2]);
  return to_array(R_cw, t_cw);
}

// Rotation slerp and camera-centre lerp between two camera->world poses.
std::array<double, 16> interpolate(const std::array<double, 16>& a, const std::array<double, 16>& b,
                                   double w) {
  Eigen::Matrix3d Ra, Rb;
  Eigen::Vector3d ta, tb;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      Ra(r, c) = a[r * 4 + c];
      Rb(r, c) = b[r * 4 + c];
    }
    ta(r) = a[r * 4 + 3];
    tb(r) = b[r * 4 + 3];
  }
  const Eigen::Quaterniond qa(Ra), qb(Rb);
  const Eigen::Matrix3d R = qa.slerp(w, qb).normalized().toRotationMatrix();
  return to_array(R, (1 - w) * ta + w * tb);
}

}  // namespace

Trajectory Trajectory::load(const std::string& path) {
  return parse(read_file_bytes(path, "trajectory file"), path);
}

Trajectory Trajectory::parse(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  Trajectory tr;
  tr.path_ = path;
  std::vector<std::pair<double, std::array<double, 16>>> good;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;  // blank lines are harmless
    std::istringstream ss(line);
    std::vector<std::string> tok;
    for (std::string s; ss >> s;) tok.push_back(s);
    std::vector<double> v;
    bool numeric = true;
    for (const auto& s : tok) {
      char* end = nullptr;
      const double x = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end != '\0') numeric = false;
      v.push_back(x);
    }
    BadLine bad;
    bad.line = lineno;
    if (!tok.empty()) {
      char* end = nullptr;
      const double t0 = std::strtod(tok[0].c_str(), &end);
      bad.has_time = end != tok[0].c_str() && *end == '\0' && std::isfinite(t0);
      bad.time = bad.has_time ? t0 : 0;
    }
    if (tok.size() != 7) {
      bad.reason = "expected 7 numbers (ts rx ry rz tx ty tz), found " + std::to_string(tok.size());
    } else if (!numeric) {
      bad.reason = "not a number";
    } else if (!std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
      bad.reason = "NaN or infinite value";
    }
    std::array<double, 16> pose{};
    if (bad.reason.empty()) {
      pose = invert_world_to_camera(&v[1], &v[4]);
      // Finite but huge values (a translation near 1e308) can still overflow in the inversion.
      if (!std::all_of(pose.begin(), pose.end(), [](double x) { return std::isfinite(x); }))
        bad.reason = "rotation or translation too large (the pose is not finite)";
    }
    if (!bad.reason.empty()) {
      tr.bad_.push_back(bad);
      continue;
    }
    good.emplace_back(v[0], pose);
  }
  std::stable_sort(good.begin(), good.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& g : good) {
    tr.times_.push_back(g.first);
    tr.poses_.push_back(g.second);
  }
  return tr;
}

Pose Trajectory::lookup(double time) const {
  Pose p;
  const long long ms = to_ms(time);
  const double t = static_cast<double>(ms) / 1000.0;
  auto bad_error = [&](const BadLine& b) {
    return FrameError(path_ + ":" + std::to_string(b.line) + ": bad trajectory line (" + b.reason +
                      ") for the frame at ts " + format_timestamp_ms(ms));
  };
  // 1. a good line whose ts rounds to the frame's ts (first one if duplicated)
  const auto lo_it = std::lower_bound(times_.begin(), times_.end(), t - kMatchWindow);
  for (auto it = lo_it; it != times_.end() && *it < t + kMatchWindow; ++it) {
    if (to_ms(*it) == ms) {
      p.valid = true;
      p.cam_to_world = poses_[it - times_.begin()];
      return p;
    }
  }
  // 2. a bad line that was this frame's pose
  for (const auto& b : bad_)
    if (b.has_time && to_ms(b.time) == ms) throw bad_error(b);
  // 3. neighbours within the window: interpolate when both sides exist, else the one
  const auto hi_it = std::upper_bound(times_.begin(), times_.end(), t);
  const bool has_hi = hi_it != times_.end() && *hi_it - t < kMatchWindow;
  const bool has_lo = hi_it != times_.begin() && t - *(hi_it - 1) < kMatchWindow;
  if (has_lo && has_hi) {
    const size_t i0 = (hi_it - 1) - times_.begin(), i1 = hi_it - times_.begin();
    const double span = times_[i1] - times_[i0];
    const double w = span > 0 ? (t - times_[i0]) / span : 0.0;
    p.valid = true;
    p.cam_to_world = interpolate(poses_[i0], poses_[i1], w);
    return p;
  }
  if (has_lo || has_hi) {
    p.valid = true;
    p.cam_to_world = poses_[has_hi ? hi_it - times_.begin() : (hi_it - 1) - times_.begin()];
    return p;
  }
  // 4. nothing good: a bad line near this ts, or one whose ts is unreadable, may have been it
  for (const auto& b : bad_)
    if ((b.has_time && std::fabs(b.time - t) < kMatchWindow) || !b.has_time) throw bad_error(b);
  return p;  // no pose
}

}  // namespace mmism::io
