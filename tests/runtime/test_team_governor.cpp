// TeamGovernor on simulated streams: frame times are a function of the team and of whether a
// competitor holds a core, as measured on a 2-core machine (1 thread 98 ms; 2 threads 64 ms
// alone, 150 ms beside a busy process).
#include "src/runtime/team_governor.h"

#include <gtest/gtest.h>

#include <functional>
#include <vector>

namespace mmism {
namespace {

struct Machine {
  bool contended = false;
  double ms(int team) const {
    if (team == 1) return 98;
    return contended ? 150 : 64;
  }
};

// Runs `frames` frames; returns the team of each.
std::vector<int> stream(TeamGovernor& g, const Machine& m, int frames) {
  std::vector<int> teams;
  for (int i = 0; i < frames; ++i) {
    const int t = g.next();
    teams.push_back(t);
    g.record(t, m.ms(t));
  }
  return teams;
}

int count(const std::vector<int>& v, int x, size_t from = 0) {
  int n = 0;
  for (size_t i = from; i < v.size(); ++i) n += v[i] == x;
  return n;
}

TEST(TeamGovernor, OneThreadRequestedIsAlwaysOne) {
  TeamGovernor g;
  g.reset(1);
  Machine m;
  m.contended = true;
  EXPECT_EQ(count(stream(g, m, 50), 1), 50);
}

TEST(TeamGovernor, UncontendedKeepsTheTeamAndProbesRarely) {
  TeamGovernor g;
  g.reset(2);
  Machine m;
  const auto teams = stream(g, m, 400);
  EXPECT_EQ(teams[0], 2);
  const int probes = count(teams, 1);
  EXPECT_GE(probes, 1);  // it does look
  // Backed-off probes: fewer than one frame in 32 after the first few (p90 untouched).
  EXPECT_LE(probes, 400 / 32 + 2);
  EXPECT_LE(count(teams, 1, 100), 300 / TeamGovernor::kMaxProbe + 2);
}

TEST(TeamGovernor, ContentionSwitchesToOneThreadQuicklyAndBack) {
  TeamGovernor g;
  g.reset(2);
  Machine m;
  stream(g, m, 200);  // settled on 2 threads, probes backed off
  m.contended = true;
  const auto busy = stream(g, m, 200);
  // Within a few frames (the window's median must turn), then one thread but for probes.
  int first_one = -1;
  for (size_t i = 0; i < busy.size(); ++i)
    if (busy[i] == 1) { first_one = int(i); break; }
  ASSERT_GE(first_one, 0);
  EXPECT_LE(first_one, TeamGovernor::kWindow + 1);
  EXPECT_GE(count(busy, 1, 10), 190 - 190 / TeamGovernor::kFirstProbe - 1);
  m.contended = false;
  const auto quiet = stream(g, m, 200);
  // Back on 2 threads after at most one probe interval.
  EXPECT_EQ(quiet.back(), 2);
  EXPECT_GE(count(quiet, 2, TeamGovernor::kMaxProbe + 1), 200 - TeamGovernor::kMaxProbe - 1 - 5);
}

TEST(TeamGovernor, ASlowProbeDoesNotSwitchAndNoisyFramesDoNotFlap) {
  TeamGovernor g;
  g.reset(2);
  // Alternating 60/70 ms two-thread frames and a 1-thread probe of 66 ms: not clearly faster.
  int switches = 0, last = 2;
  for (int i = 0; i < 300; ++i) {
    const int t = g.next();
    if (t != last && i > 0) ++switches;
    last = t;
    g.record(t, t == 2 ? (i % 2 ? 60.0 : 70.0) : 66.0);
  }
  // Only probes (each one out and back): no frame pairs of lasting switches.
  int ones = 0;
  g.reset(2);
  for (int i = 0; i < 300; ++i) {
    const int t = g.next();
    ones += t == 1;
    g.record(t, t == 2 ? (i % 2 ? 60.0 : 70.0) : 66.0);
  }
  EXPECT_LE(ones, 300 / 32 + 2);
  EXPECT_LE(switches, 2 * (300 / 32 + 2));
}

// One-thread frames between the switch (its probe frame) and the first re-check at two threads.
int first_recheck_after_switch(double contended_two_thread_ms) {
  TeamGovernor g;
  g.reset(2);
  int t = 0, switched = -1;
  for (int i = 0; i < 200; ++i) {
    t = g.next();
    if (switched >= 0 && t == 2) return i - switched - 1;
    g.record(t, t == 1 ? 98.0 : contended_two_thread_ms);
    if (switched < 0 && t == 1) switched = i;
  }
  return -1;
}

TEST(TeamGovernor, ADecisiveSwitchRechecksLater) {
  // Beside a second stream a two-thread frame is about twice as slow as one thread (98 vs 200 ms):
  // the switch is clear, so its first re-check (the stream's slowest frame) waits 2 x kFirstProbe.
  EXPECT_EQ(first_recheck_after_switch(200), 2 * TeamGovernor::kFirstProbe);
  // A marginal switch (98 vs 125 ms) is re-checked after kFirstProbe.
  EXPECT_EQ(first_recheck_after_switch(125), TeamGovernor::kFirstProbe);
}

}  // namespace
}  // namespace mmism
