// Per-stage wall-clock timing with FLOP counts, collected into Result::timings.
#pragma once
#include <chrono>
#include <string>
#include <vector>

#include <mmism/mmism.h>

namespace mmism {

// Entries named "<part> cpu" are thread time of parts that overlap inside a stage
// (detector3d.h); their FLOPs are already in the stage's own entry, so a frame's total
// counts each stage once by leaving them out.
inline bool is_overlapped_part(const std::string& stage) {
  static const std::string suffix = " cpu";
  return stage.size() > suffix.size() &&
         stage.compare(stage.size() - suffix.size(), suffix.size(), suffix) == 0;
}

class StageTimer {
 public:
  explicit StageTimer(std::vector<StageTime>* out) : out_(out) {}
  // Starts timing `name`; the returned scope records on destruction.
  class Scope {
   public:
    Scope(std::vector<StageTime>* out, std::string name, double gflop)
        : out_(out), name_(std::move(name)), gflop_(gflop), t0_(std::chrono::steady_clock::now()) {}
    ~Scope() {
      if (!out_) return;
      double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
      out_->push_back({name_, ms, gflop_});
    }
   private:
    std::vector<StageTime>* out_;
    std::string name_;
    double gflop_;
    std::chrono::steady_clock::time_point t0_;
  };
  Scope scope(std::string name, double gflop = 0) { return Scope(out_, std::move(name), gflop); }

 private:
  std::vector<StageTime>* out_;
};

}  // namespace mmism
