#include "tests/common/alloc_counter.h"

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <execinfo.h>
#include <unistd.h>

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

inline void count() {
  if (!g_counting.load(std::memory_order_relaxed)) return;
  const long n = g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (g_trace && n < 4000) {
    g_counting = false;  // backtrace itself may allocate
    void* frames[24];
    const int k = backtrace(frames, 24);
    backtrace_symbols_fd(frames, k, 2);
    if (write(2, "----\n", 5) < 0) {}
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

namespace mmism::test {

void alloc_count_start() {
  g_trace = std::getenv("MMISM_TRACE_ALLOC") != nullptr;
  g_allocs = 0;
  g_counting = true;
}

long alloc_count_stop() {
  g_counting = false;
  return g_allocs.load();
}

}  // namespace mmism::test
