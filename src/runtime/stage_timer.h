// Per-stage wall-clock timing with FLOP counts, collected into Result::timings.
#pragma once
#include <chrono>
#include <string>
#include <vector>

#include <mmism/mmism.h>

namespace mmism {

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
