#include "src/runtime/team_governor.h"

#include <algorithm>

namespace mmism {

void TeamGovernor::reset(int team) {
  requested_ = current_ = std::max(1, team);
  other_ms_ = 0;
  filled_ = pos_ = since_probe_ = 0;
  interval_ = kFirstLook;
}

int TeamGovernor::next() const {
  if (requested_ <= 1) return 1;
  // Early: the team in use has slowed down so far that the other one, as fast as at its last
  // probe, would now win.
  const bool early = since_probe_ >= kWindow && filled_ >= kWindow && other_ms_ > 0 &&
                     kSwitchRatio * current_estimate() > other_ms_;
  const bool probe = since_probe_ >= interval_ || early;
  if (!probe) return current_;
  return current_ == 1 ? requested_ : 1;
}

double TeamGovernor::current_estimate() const {
  static_assert(kWindow == 3, "the median below is of three frames");
  const double a = window_[0], b = window_[1], c = window_[2];
  if (filled_ == 1) return a;
  if (filled_ == 2) return std::max(a, b);  // the slower of two: no switch on one lucky frame
  return std::max(std::min(a, b), std::min(std::max(a, b), c));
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
    const bool decisive = ms < kDecisiveRatio * current_estimate();
    other_ms_ = current_estimate();
    current_ = team;
    window_[0] = ms;  // the probe is the new team's first frame
    pos_ = filled_ = 1;
    interval_ = decisive ? 2 * kFirstProbe : kFirstProbe;
  } else {
    other_ms_ = ms;
    interval_ = interval_ < kFirstProbe ? kFirstProbe : std::min(2 * interval_, kMaxProbe);
  }
}

}  // namespace mmism
