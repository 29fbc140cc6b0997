// Atomic file writing (temp file in the same directory + rename) and small 4x4 helpers.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <Eigen/Geometry>

#include "src/io/write.h"

namespace mmism::io {

namespace {
std::string errno_text() { return std::strerror(errno); }
}  // namespace

bool file_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

void make_dirs(const std::string& dir) {
  if (dir.empty()) return;
  std::string cur;
  size_t pos = 0;
  while (pos != std::string::npos) {
    pos = dir.find('/', pos + 1);
    cur = dir.substr(0, pos);
    if (cur.empty()) continue;
    struct stat st;
    if (::stat(cur.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode)) throw std::runtime_error(cur + ": exists and is not a directory");
      continue;
    }
    if (::mkdir(cur.c_str(), 0777) != 0 && errno != EEXIST)
      throw std::runtime_error(cur + ": cannot create directory: " + errno_text());
  }
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  size_t slash = path.rfind('/');
  std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash);
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  // The pid keeps two processes (shards sharing a folder by mistake) from sharing a temp file.
  std::string tmp = dir + "/." + name + ".tmp" + std::to_string(::getpid());
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(path + ": cannot write: " + errno_text());
  bool ok = bytes.empty() || std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  ok = (std::fflush(f) == 0) && ok;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    std::string why = errno_text();
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + why);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string why = errno_text();
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": rename failed: " + why);
  }
}

std::array<double, 16> multiply(const std::array<double, 16>& A, const std::array<double, 16>& B) {
  std::array<double, 16> C{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += A[i * 4 + k] * B[k * 4 + j];
      C[i * 4 + j] = s;
    }
  return C;
}

std::array<double, 16> invert_rigid(const std::array<double, 16>& T) {
  std::array<double, 16> R{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i * 4 + j] = T[j * 4 + i];
  for (int i = 0; i < 3; ++i)
    R[i * 4 + 3] = -(R[i * 4 + 0] * T[3] + R[i * 4 + 1] * T[7] + R[i * 4 + 2] * T[11]);
  R[15] = 1;
  return R;
}

std::array<double, 16> rigid_from_axis_angle(const std::array<double, 6>& v) {
  Eigen::Vector3d aa(v[0], v[1], v[2]);
  double angle = aa.norm();
  Eigen::Matrix3d R = angle > 0 ? Eigen::AngleAxisd(angle, aa / angle).toRotationMatrix()
                                : Eigen::Matrix3d::Identity();
  std::array<double, 16> T{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T[i * 4 + j] = R(i, j);
    T[i * 4 + 3] = v[3 + i];
  }
  T[15] = 1;
  return T;
}

}  // namespace mmism::io
