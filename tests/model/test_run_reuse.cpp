// Model::run(frame, tasks, state, Result&) reuses the caller's Result: after the first frame, a
// run with the same tasks allocates nothing on any thread (tests/common/alloc_counter), with
// every task on, for 1 and 2 threads, through the public API only.
#include <gtest/gtest.h>

#include <execinfo.h>

#include "tests/common/alloc_counter.h"
#include <mmism/mmism.h>
#include "tests/model/test_frame.h"

namespace {

const std::string kAll = MMISM_GOLDEN_DIR "/model_weights/random.safetensors";

TEST(ModelRunReuse, NoAllocationAfterTheFirstFrame) {
  mmism::Options o;
  o.threads = 2;
  auto model = mmism::Model::load(kAll, o);
  auto state = model->new_state();
  state->set_adaptive_threads(false);  // no 1-thread probe frame: 2 threads run the lanes
  mmism::test::TestFrame a = mmism::test::make_frame(0), b = mmism::test::make_frame(1);
  {
    void* f[4];
    backtrace(f, 4);  // loads libgcc's unwinder now, not while counting (MMISM_TRACE_ALLOC)
  }
  mmism::Result r;
  for (int threads : {1, 2}) {
    state->set_threads(threads);
    model->run(a.frame, mmism::Tasks::all(), *state, r);  // first frame: buffers, thread pool
    model->run(b.frame, mmism::Tasks::all(), *state, r);  // ego-motion now has a previous frame
    mmism::test::alloc_count_start();
    model->run(b.frame, mmism::Tasks::all(), *state, r);
    EXPECT_EQ(mmism::test::alloc_count_stop(), 0) << "allocations in run() with " << threads << " threads";
    EXPECT_EQ(r.threads, threads);
    EXPECT_TRUE(r.has_ego);
    EXPECT_EQ(r.depth.size(), 256u * 192u);
    EXPECT_EQ(r.timings.back().name, "total");
  }
  // The counter sees the allocations of the convenience form, which makes a new Result.
  mmism::test::alloc_count_start();
  mmism::Result fresh = model->run(b.frame, mmism::Tasks::all(), *state);
  EXPECT_GT(mmism::test::alloc_count_stop(), 0);
}

}  // namespace
