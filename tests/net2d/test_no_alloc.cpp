// Network2D::run allocates nothing once the state is planned (COMMON.md: hot paths allocate
// nothing). This binary interposes glibc's malloc family and counts calls made during run():
// that catches std containers, operator new and Eigen's heap blocks alike, on every thread.
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <execinfo.h>
#include <unistd.h>

#include "model/network2d.h"
#include "net2d_test_util.h"
#include "weights/config.h"
#include "weights/weights_file.h"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
}

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocs{0};
std::atomic<bool> g_trace{false};
// MMISM_TRACE_ALLOC=1 prints a backtrace of the first allocations seen while counting.
inline void count() {
  if (!g_counting.load(std::memory_order_relaxed)) return;
  const long n = g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (g_trace && n < 4000) {
    g_counting = false;
    void* frames[24];
    const int k = backtrace(frames, 24);
    backtrace_symbols_fd(frames, k, 2);
    write(2, "----\n", 5);
    g_counting = true;
  }
}
}  // namespace

extern "C" {
void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(size_t a, size_t n) {
  count();
  return __libc_memalign(a, n);
}
void* aligned_alloc(size_t a, size_t n) {
  count();
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, size_t a, size_t n) {
  count();
  *p = __libc_memalign(a, n);
  return *p ? 0 : ENOMEM;
}
}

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
  g_trace = std::getenv("MMISM_TRACE_ALLOC") != nullptr;
  for (int threads : {1, 2}) {
    net.run(as_chw(rgb), as_chw(sp), req, *state, threads, &times);  // thread pool, first touch
    times.clear();
    g_allocs = 0;
    g_counting = true;
    net.run(as_chw(rgb), as_chw(sp), req, *state, threads, &times);
    g_counting = false;
    EXPECT_EQ(g_allocs.load(), 0) << "allocations in run() with " << threads << " threads";
    times.clear();
  }
  // The counter works: a planned-state-free allocation is seen.
  g_allocs = 0;
  g_counting = true;
  std::vector<float>* v = new std::vector<float>(10);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocs.load(), 2);
}

}  // namespace
}  // namespace mmism
