// side_by_side (src/model/side_by_side.h), which runs the 2D heads beside the depth head:
// the two pieces run at the same time on two threads of one region, each calling kernels with
// threads = 1; a barrier in such a one-thread body waits for nobody (it must not bind to the
// outer region and wait for the other piece); an exception from either reaches the caller once
// both are done, the first piece's first.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "src/model/side_by_side.h"

namespace mmism {
namespace {

// Spins (yielding) until flag is set or 10 s pass; true if it was set. A failing test ends
// instead of hanging.
bool wait_for(const std::atomic<bool>& flag) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!flag.load()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::yield();
  }
  return true;
}

#ifdef _OPENMP
TEST(SideBySide, RunsThePiecesAtTheSameTime) {
  std::atomic<bool> a_started{false}, b_started{false};
  bool a_saw_b = false, b_saw_a = false;
  std::thread::id a_thread, b_thread;
  side_by_side(
      [&] {
        a_thread = std::this_thread::get_id();
        a_started = true;
        a_saw_b = wait_for(b_started);
      },
      [&] {
        b_thread = std::this_thread::get_id();
        b_started = true;
        b_saw_a = wait_for(a_started);
      });
  EXPECT_TRUE(a_saw_b);
  EXPECT_TRUE(b_saw_a);
  EXPECT_EQ(a_thread, std::this_thread::get_id());  // the first piece on the calling thread
  EXPECT_NE(b_thread, a_thread);
}
#endif

TEST(SideBySide, ABarrierInAOneThreadBodyWaitsForNobody) {
  // The first piece passes the barriers of its one-thread kernels while the second waits for it
  // to finish; a barrier bound to the outer two-thread region would wait for the second piece.
  std::atomic<bool> a_done{false};
  bool b_saw_a = false;
  int passed = 0, team = 0;
  side_by_side(
      [&] {
        for (int i = 0; i < 3; ++i)
          kern::parallel(1, [&](int, int) {
            kern::barrier();
            team = kern::body_team();
            ++passed;
          });
        a_done = true;
      },
      [&] { b_saw_a = wait_for(a_done); });
  EXPECT_TRUE(b_saw_a);
  EXPECT_EQ(passed, 3);
  EXPECT_EQ(team, 1);
  EXPECT_EQ(kern::body_team(), 1);  // restored after the region
}

TEST(SideBySide, AnExceptionReachesTheCallerAfterBothPiecesFinished) {
  bool a_done = false;
  try {
    side_by_side([&] { a_done = true; }, [] { throw std::runtime_error("the second piece failed"); });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "the second piece failed");
  }
  EXPECT_TRUE(a_done);
  bool b_done = false;
  try {
    side_by_side([] { throw std::invalid_argument("the first piece failed"); }, [&] { b_done = true; });
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "the first piece failed");
  }
  EXPECT_TRUE(b_done);
}

TEST(SideBySide, WhenBothFailTheFirstPiecesErrorIsRethrown) {
  try {
    side_by_side([] { throw std::runtime_error("first"); }, [] { throw std::logic_error("second"); });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "first");
  } catch (const std::logic_error& e) {
    ADD_FAILURE() << "got the second piece's error: " << e.what();
  }
}

TEST(SideBySide, InsideAnOuterRegionBothPiecesRun) {
  // Called from inside a parallel region (no second thread for a nested one): both pieces run.
  std::atomic<int> ran{0};
  kern::parallel(2, [&](int t, int) {
    if (t == 0) side_by_side([&] { ++ran; }, [&] { ++ran; });
  });
  EXPECT_EQ(ran.load(), 2);
}

}  // namespace
}  // namespace mmism
