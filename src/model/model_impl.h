// The insides of the public Model and State (include/mmism/mmism.h keeps them opaque). Only the
// library includes this: model.cpp and, through detail::Access, internal code that needs them.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/model/detector3d.h"
#include "src/model/network2d.h"
#include "src/runtime/team_governor.h"
#include "src/runtime/tensor.h"
#include "src/weights/config.h"

namespace mmism {

// The library's names for the private insides (Access is the friend of Model and State).
namespace detail {
struct Access {
  using ModelImpl = Model::Impl;
  using StateImpl = State::Impl;
  static const ModelImpl& impl(const Model& m) { return *m.impl_; }
  static StateImpl& impl(State& s) { return *s.impl_; }
  static const StateImpl& impl(const State& s) { return *s.impl_; }
};
using ModelImpl = Access::ModelImpl;
using StateImpl = Access::StateImpl;
}  // namespace detail

struct Model::Impl {
  std::string source;
  std::string checksum;
  bool random_init = false;  // metadata "random_init" = "true": untrained test weights
  std::string config_text;
  Config cfg;
  Tasks available;
  int threads = 1;
  bool adapt_threads = true;  // Options::adapt_threads
  LogCallback log;
  ProgressCallback progress;
  std::unique_ptr<Network2D> net2d;
  std::unique_ptr<Detector3D> det3d;  // only when the file holds "det"

  void say(LogLevel level, const std::string& msg) const {
    if (log) log(level, msg);
  }
  // Reports a finished part; throws Error when the callback asks to abort.
  void report(const char* part, double fraction) const {
    if (progress && !progress(part, fraction))
      throw Error(std::string("run: aborted by the progress callback after ") + part);
  }
};

struct State::Impl {
  const detail::ModelImpl* model = nullptr;
  int threads = 0;  // 0 = model default
  int adapt = -1;   // -1 = the model's Options::adapt_threads, else 0 / 1
  TeamGovernor governor;
  uint32_t governed_tasks = 0;  // the tasks the governor's frame times are of
  std::unique_ptr<Network2DState> s2d;
  std::unique_ptr<Detector3DState> s3d;
  std::vector<StageTime> side_timings;  // the 3D lane's stages while it runs beside the 2D heads
  // Inputs of the last run, planned once (docs/model.md §0).
  Tensor rgb;     // [1, 3, H, W] normalised
  Tensor sparse;  // [1, 2, H/4, W/4]
  Tensor rgb_u8;  // [H, W, 3] the raw values, for dump
  Tensor K;       // [4]
  Tensor pose;    // [4, 4]
  bool ran_2d = false, ran_3d = false, had_pose = false;
};

}  // namespace mmism
