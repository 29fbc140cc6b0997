// How many threads the next frame of a stream gets: the requested team, or one thread when the
// team is slower than one thread because another process holds a core.
//
// Why: a frame is a few hundred parallel regions, each ending in a barrier. When a competitor
// takes one of two cores, every barrier waits for the descheduled team member, and a two-thread
// frame runs 1.2-2x (busy loop) or 2-10x (a second two-thread stream) slower than one thread on
// the free core would. No split of the work between two threads can beat one thread on one core
// there, so the stream drops to one thread while that is faster and comes back when it is not.
//
// How: the governor only sees frame wall times. It keeps the last few frames of the team in use
// and, now and then, runs one probe frame with the other team. A probe that is clearly faster
// (kSwitchRatio) switches teams. Probes back off (kFirstProbe .. kMaxProbe frames apart) while
// they keep confirming the choice (a new stream probes after kFirstLook frames, then kFirstProbe
// .. kMaxProbe apart), and come early when the team in use slows down past the last probe of
// the other one. A decisive switch (kDecisiveRatio: a second stream on the other core makes a
// two-thread frame about twice as slow) waits twice kFirstProbe before its first re-check: a
// probe of the bigger team beside a competitor is the slowest frame of the stream and slows the
// competitor's frames too, so early re-checks of a clear result are what made the p90 tail. Outputs do not depend on the thread count (the kernels split work
// without changing any sum's order), so switching changes only timing.
#pragma once
#include <array>

namespace mmism {

class TeamGovernor {
 public:
  static constexpr int kFirstLook = 2;     // frames of a new stream before its first probe
  static constexpr int kFirstProbe = 16;   // frames between probes after a switch
  static constexpr int kMaxProbe = 64;     // ... at most, while probes confirm the choice
  static constexpr double kSwitchRatio = 0.85;  // a probe this much faster switches teams
  static constexpr double kDecisiveRatio = 0.7;  // ... and this much faster re-checks later
  static constexpr int kWindow = 3;        // frames of the team in use behind its estimate

  // Starts over for a stream that asks for `team` threads (also when the work per frame
  // changes, e.g. other tasks): the requested team first.
  void reset(int team);
  int requested() const { return requested_; }
  // Threads for the next frame.
  int next() const;
  // The frame just run with `team` threads took `ms`.
  void record(int team, double ms);

 private:
  double current_estimate() const;  // median of the window
  int requested_ = 1;
  int current_ = 1;        // the team in use
  double other_ms_ = 0;    // the last probe of the other team (0 = none yet)
  std::array<double, kWindow> window_{};
  int filled_ = 0, pos_ = 0;
  int since_probe_ = 0, interval_ = kFirstProbe;
};

}  // namespace mmism
