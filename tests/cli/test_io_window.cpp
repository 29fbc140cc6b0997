// tools/cli/io_window.h: open windows never block, a closed one blocks until open() or the
// limit, and open() wakes every waiter.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "tools/cli/io_window.h"

namespace mmism::cli {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

TEST(IoWindow, OpenAtStartAndAfterOpen) {
  IoWindow w;
  auto t = Clock::now();
  w.wait(milliseconds(2000));
  w.close();
  w.open();
  w.wait(milliseconds(2000));
  EXPECT_LT(ms_since(t), 1000.0);
}

TEST(IoWindow, ClosedWaitsForOpen) {
  IoWindow w;
  w.close();
  std::atomic<int> through{0};
  std::thread a([&] { w.wait(milliseconds(20000)); ++through; });
  std::thread b([&] { w.wait(milliseconds(20000)); ++through; });
  std::this_thread::sleep_for(milliseconds(100));
  EXPECT_EQ(through.load(), 0);
  w.open();
  a.join();
  b.join();
  EXPECT_EQ(through.load(), 2);
}

TEST(IoWindow, ClosedWaitEndsAtTheLimit) {
  IoWindow w;
  w.close();
  const auto t = Clock::now();
  w.wait(milliseconds(50));
  EXPECT_GE(ms_since(t), 45.0);
}

}  // namespace
}  // namespace mmism::cli
