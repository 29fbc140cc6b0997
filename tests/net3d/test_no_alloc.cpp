// run() of the 3D branch allocates nothing once the state is planned: every malloc-family call
// on every thread is counted around a second run (tests/common/alloc_counter).
#include <gtest/gtest.h>

#include <vector>

#include "tests/common/alloc_counter.h"
#include "tests/net3d/room_input.h"

namespace mmism {
namespace {

TEST(Det3dRun, AllocatesNothingAfterPlanning) {
  const test::RoomInput room;
  Detector3D det(room.weights, room.cfg);
  auto state = det.make_state(2);
  const Det3DInput in = room.input();
  std::vector<StageTime> times;
  times.reserve(256);
  for (int threads : {1, 2}) {
    det.run(in, *state, threads, &times);  // warm-up (thread teams)
    for (bool with_times : {false, true}) {
      times.clear();
      test::alloc_count_start();
      det.run(in, *state, threads, with_times ? &times : nullptr);
      EXPECT_EQ(test::alloc_count_stop(), 0) << threads << " threads, timings " << with_times;
    }
  }
  EXPECT_FALSE(Detector3D::boxes(*state).empty());
}

}  // namespace
}  // namespace mmism
