// Network2D::run allocates nothing once the state is planned (COMMON.md: hot paths allocate
// nothing). Allocations are counted by tests/common/alloc_counter (glibc's malloc family interposed).
#include <gtest/gtest.h>

#include <execinfo.h>

#include <vector>

#include "tests/common/alloc_counter.h"

#include "src/model/network2d.h"
#include "src/weights/config.h"
#include "src/weights/weights_file.h"
#include "tests/net2d/net2d_test_util.h"

namespace mmism {
namespace {

TEST(Network2D, RunAllocatesNothing) {
  WeightsFile w = WeightsFile::open(test::golden("net2d_f32.safetensors"));
  Config cfg = parse_config(w.config_json(), w.source());
  Network2D net(w, cfg);
  auto state = net.make_state();
  Tensor rgb = test::load("f32/frame1_rgb.npy"), sp = test::load("f32/frame1_sparse.npy");
  Net2DRequest req;
  req.depth = req.seg = req.pose = req.ego = true;
  std::vector<StageTime> times;
  times.reserve(64);
  {
    void* f[4];
    backtrace(f, 4);  // loads libgcc's unwinder now, not while counting
  }
  for (int threads : {1, 2}) {
    net.run(as_chw(rgb), as_chw(sp), req, *state, threads, &times);  // thread pool, first touch
    times.clear();
    test::alloc_count_start();
    net.run(as_chw(rgb), as_chw(sp), req, *state, threads, &times);
    EXPECT_EQ(test::alloc_count_stop(), 0) << "allocations in run() with " << threads << " threads";
    times.clear();
  }
  // The counter works: a planned-state-free allocation is seen.
  test::alloc_count_start();
  std::vector<float>* v = new std::vector<float>(10);
  const long seen = test::alloc_count_stop();
  delete v;
  EXPECT_GE(seen, 2);
}

}  // namespace
}  // namespace mmism
