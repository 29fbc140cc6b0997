// `mmism bench --contend busy|twin`: a competing process the bench starts before its contended
// measurement and stops after it, so contention is measured the same way every time.
//   busy  a spinning child pinned to the machine's last core
//   twin  a second `mmism bench` with the same weights, tasks and threads, timing frames until
//         it is stopped (the hidden `bench --competitor` mode: "ready" on stdout after its
//         first frame, then frames until killed)
#pragma once
#include <string>
#include <sys/types.h>

namespace mmism::cli {

class Competitor {
 public:
  // Starts `kind` ("busy" or "twin") and returns once it competes: busy at once, twin after
  // its first frame (weights, tasks, threads: what the twin runs). Throws std::runtime_error
  // when it cannot start or the twin exits first.
  // A twin runs with --fixed-threads when `fixed_threads` (like the bench that starts it).
  Competitor(const std::string& kind, const std::string& weights, const std::string& tasks, int threads,
             bool fixed_threads = false);
  ~Competitor();  // stops it (SIGKILL) and reaps it
  Competitor(const Competitor&) = delete;
  Competitor& operator=(const Competitor&) = delete;
  pid_t pid() const { return pid_; }

 private:
  void stop();
  pid_t pid_ = -1;
};

}  // namespace mmism::cli
