#include "src/runtime/team_governor.h"

#include <algorithm>

namespace mmism {

void TeamGovernor::reset(int team) {
  requested_ = current_ = std::max(1, team);
  other_ms_ = 0;
  filled_ = pos_ = since_probe_ = 0;
  interval_ = kFirstProbe;
}

int TeamGovernor::next() const {
  if (requested_ <= 1) return 1;
  // Early: the team in use has slowed down so far that the other one, as fast as at its last
  // probe, would now win.
  const bool early = since_probe_ >= kWindow && filled_ >= 3 && other_ms_ > 0 &&
                     kSwitchRatio * current_estimate() > other_ms_;
  const bool probe = since_probe_ >= interval_ || early;
  if (!probe) return current_;
  return current_ == 1 ? requested_ : 1;
}

double TeamGovernor::current_estimate() const {
  std::array<double, kWindow> w = window_;
  std::sort(w.begin(), w.begin() + filled_);
  return w[filled_ / 2];
}

void TeamGovernor::record(int team, double ms) {
  if (requested_ <= 1) return;
  if (team == current_) {
    window_[pos_] = ms;
    pos_ = (pos_ + 1) % kWindow;
    filled_ = std::min(filled_ + 1, kWindow);
    ++since_probe_;
    return;
  }
  // A probe of the other team.
  since_probe_ = 0;
  if (filled_ > 0 && ms < kSwitchRatio * current_estimate()) {
    other_ms_ = current_estimate();
    current_ = team;
    window_[0] = ms;  // the probe is the new team's first frame
    pos_ = filled_ = 1;
    interval_ = kFirstProbe;
  } else {
    other_ms_ = ms;
    interval_ = std::min(2 * interval_, kMaxProbe);
  }
}

}  // namespace mmism
