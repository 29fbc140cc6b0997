// Atomic file writing (temp file in the same directory + rename) and small 4x4 helpers.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

namespace {

// MMISM_FAULT=<fault>[:<part of the path>], for the fault-injection tests of `mmism run`:
//   abort_after_temp_write  the process aborts after the temp file is written, before rename
//   fail_write              the write fails as on a full disk (ENOSPC)
bool fault(const char* name, const std::string& path) {
  const char* env = std::getenv("MMISM_FAULT");
  if (!env) return false;
  const std::string f(env);
  const size_t colon = f.find(':');
  if (f.compare(0, colon, name) != 0) return false;
  return colon == std::string::npos || path.find(f.substr(colon + 1)) != std::string::npos;
}

bool write_all(int fd, const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += size_t(n);
  }
  return true;
}

// The rename is durable only once the directory entry is on disk too.
void sync_dir(const std::string& dir, const std::string& path) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(path + ": cannot open its folder to sync: " + errno_text());
  const bool ok = ::fsync(fd) == 0 || errno == EINVAL;  // some filesystems cannot sync folders
  const std::string why = errno_text();
  ::close(fd);
  if (!ok) throw std::runtime_error(path + ": folder sync failed: " + why);
}

}  // namespace

std::string temp_path_for(const std::string& path) {
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash);
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  // The pid keeps two processes (shards sharing a folder by mistake) from sharing a temp file.
  return dir + "/." + name + ".tmp" + std::to_string(::getpid());
}

bool is_temp_name(const std::string& name) {
  const size_t t = name.rfind(".tmp");
  return name.size() > 1 && name[0] == '.' && t != std::string::npos && t > 1 && t + 4 < name.size() &&
         name.find_first_not_of("0123456789", t + 4) == std::string::npos;
}

void write_file_atomic(const std::string& path, const std::string& bytes, Durability durability) {
  const bool sync = durability == Durability::Fsync;
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash);
  const std::string tmp = temp_path_for(path);
  if (fault("fail_write", path))
    throw std::runtime_error(path + ": write failed: " + std::strerror(ENOSPC) + " (MMISM_FAULT)");
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) throw std::runtime_error(path + ": cannot write: " + errno_text());
  // fsync before rename: after a crash the name points at the whole new file or the old one.
  bool ok = write_all(fd, bytes) && (!sync || ::fsync(fd) == 0);
  std::string why = errno_text();
  if (::close(fd) != 0 && ok) {
    ok = false;
    why = errno_text();
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + why);
  }
  if (fault("abort_after_temp_write", path)) std::abort();
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    why = errno_text();
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": rename failed: " + why);
  }
  if (sync) sync_dir(dir, path);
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
