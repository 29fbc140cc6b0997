// Output folder ownership, scene locks and temp-file cleanup of `mmism run`: see run_output_dir.h.
#include "tools/cli/run_output_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/io/write.h"

namespace mmism::cli {
namespace fs = std::filesystem;

namespace {
const char* const kLockName = ".mmism.lock";
}

void claim_output_dir(const std::string& out, const std::string& weights, const std::string& checksum,
                      const std::string& tasks, bool overwrite) {
  const std::string path = out + "/mmism_output.json";
  std::ifstream in(path);
  if (in && !overwrite) {
    std::stringstream ss;
    ss << in.rdbuf();
    std::string had;
    try {
      had = nlohmann::json::parse(ss.str()).at("weights_checksum").get<std::string>();
    } catch (const std::exception&) {
      throw std::runtime_error(path + ": unreadable record of the weights this folder was made with "
                               "(--overwrite replaces it)");
    }
    if (had != checksum)
      throw std::runtime_error(out + " holds outputs of weights with checksum " + had + ", not " + checksum +
                               " (" + weights + "): use another --out, or --overwrite to replace them");
  }
  const nlohmann::json j = {{"weights", weights}, {"weights_checksum", checksum}, {"tasks", tasks}};
  io::write_file_atomic(path, j.dump(1) + "\n");
}

SceneLock::SceneLock(const std::string& scene_dir) {
  const std::string path = scene_dir + "/" + kLockName;
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot create lock file: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw std::runtime_error(scene_dir + ": another mmism run is writing this scene (lock " + path + ")");
    throw std::runtime_error(path + ": cannot lock: " + std::strerror(err));
  }
}

SceneLock::~SceneLock() {
  if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

void remove_outputs(const std::string& scene_dir) {
  std::error_code ec;
  for (fs::directory_iterator it(scene_dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename() == kLockName) continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
    if (rm) throw std::runtime_error(it->path().string() + ": cannot remove (--overwrite): " + rm.message());
  }
  if (ec) throw std::runtime_error(scene_dir + ": cannot list folder: " + ec.message());
}

void remove_stale_temps(const std::string& scene_dir) {
  std::vector<fs::path> stale;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(scene_dir, ec), end; !ec && it != end; it.increment(ec))
    if (io::is_temp_name(it->path().filename().string())) stale.push_back(it->path());
  if (ec) throw std::runtime_error(scene_dir + ": cannot list folder: " + ec.message());
  for (const auto& f : stale) {
    std::error_code rm;
    fs::remove(f, rm);
    if (rm) throw std::runtime_error(f.string() + ": cannot remove stale temp file: " + rm.message());
  }
}

}  // namespace mmism::cli
