// The output folder of `mmism run` as a whole: which weights it was made with, one writer per
// scene at a time, no stale temp files. (docs/interfaces.md "Outputs of mmism run".)
#pragma once
#include <string>

namespace mmism::cli {

// OUT/mmism_output.json records the weights checksum and tasks of the run that made OUT. A run
// with other weights into it would mix frames of two models under one summary: refused (throws
// std::runtime_error naming both checksums) unless `overwrite`. Writes the record for this run;
// throws naming the file when OUT is not writable.
void claim_output_dir(const std::string& out, const std::string& weights, const std::string& checksum,
                      const std::string& tasks, bool overwrite);

// An exclusive flock on <scene_dir>/.mmism.lock for the object's life (released by the kernel
// if the process dies). Throws std::runtime_error when another run holds it.
class SceneLock {
 public:
  explicit SceneLock(const std::string& scene_dir);
  ~SceneLock();
  SceneLock(const SceneLock&) = delete;
  SceneLock& operator=(const SceneLock&) = delete;

 private:
  int fd_ = -1;
};

// Everything in scene_dir but the lock file (--overwrite).
void remove_outputs(const std::string& scene_dir);
// Temp files (".<name>.tmp<pid>") of killed runs in scene_dir and its sub-folders; the caller
// holds the scene's lock, so none of them belongs to a live writer.
void remove_stale_temps(const std::string& scene_dir);

}  // namespace mmism::cli
