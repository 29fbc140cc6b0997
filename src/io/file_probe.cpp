// stat()/open() with errno kept: see file_probe.h.
#include "src/io/file_probe.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "src/io/scene.h"

namespace mmism::io {
namespace {

[[noreturn]] void fail_errno(const std::string& path, const char* what, int err) {
  throw FrameError(path + ": cannot read " + what + ": " + std::strerror(err));
}

void require_regular(const std::string& path, const char* what, mode_t mode) {
  if (!S_ISREG(mode)) throw FrameError(path + ": " + what + " is not a regular file");
}

}  // namespace

bool regular_file_at(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec);
}

bool folder_at(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_directory(p, ec);
}

bool file_present(const std::string& path, const char* what) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    // ENOTDIR: a path component is a file, so nothing can be at the path (absent, not broken).
    if (errno == ENOENT || errno == ENOTDIR) return false;
    fail_errno(path, what, errno);
  }
  require_regular(path, what, st.st_mode);
  return true;
}

std::string read_file_bytes(const std::string& path, const char* what) {
  if (!file_present(path, what)) throw FrameError(path + ": missing " + what);
  // O_NONBLOCK: a FIFO swapped in after the stat must not hang the run; fstat rejects it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail_errno(path, what, errno);
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    fail_errno(path, what, err);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    require_regular(path, what, st.st_mode);
  }
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      fail_errno(path, what, err);
    }
    bytes.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return bytes;
}

}  // namespace mmism::io
