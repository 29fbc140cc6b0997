// Internal (kernel .cpp files): OpenMP team sizing. Every kernel takes its thread count as an
// argument and opens its own team with num_threads(), so no global OpenMP or Eigen thread state
// is read or changed and concurrent callers never interfere.
#pragma once
#include <cstdint>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mmism {
namespace kern {

// A valid num_threads() argument: values below 1 mean one thread.
inline int team(int threads) { return threads < 1 ? 1 : threads; }

// Below this many elements, element-wise kernels run on the calling thread only: forking a
// team costs more than the work.
constexpr int64_t kParallelMinElems = int64_t(1) << 15;

// Below this many FLOPs a conv or GEMM runs on the calling thread: a fork/join costs a few
// microseconds, more than such a layer takes.
constexpr double kParallelMinFlops = 1e6;

// No thread_index() / team_size() here on purpose: inside a body run directly within an outer
// region (src/model/side_by_side.h) omp_get_thread_num() names the outer team's thread, not the
// body's; a body takes its thread index and team from its (t, nt) arguments.

// The team of the parallel() body the calling thread is in: 1 outside any, and for a body run
// directly (threads <= 1) even inside an outer region, where an omp barrier would bind to the
// outer team and wait for threads busy with other work (src/model/side_by_side.h).
inline int& body_team() {
  thread_local int team = 1;
  return team;
}
class BodyTeam {  // sets body_team() for the duration of one body
 public:
  explicit BodyTeam(int team) : saved_(body_team()) { body_team() = team; }
  ~BodyTeam() { body_team() = saved_; }
  BodyTeam(const BodyTeam&) = delete;
  BodyTeam& operator=(const BodyTeam&) = delete;
 private:
  int saved_;
};

// body(t, nt) for t = 0 .. nt-1 on a team of `threads`. With threads <= 1 the body runs
// directly on the calling thread: libgomp allocates (and frees) a team for every parallel
// region it enters, even a one-thread or if(false) one, and run() must allocate nothing. A
// team of the same size as the previous one is reused without allocating.
template <class Body>
inline void parallel(int threads, Body&& body) {
#ifdef _OPENMP
  if (threads > 1) {
#pragma omp parallel num_threads(threads)
    {
      const int nt = omp_get_num_threads();
      BodyTeam in_team(nt);
      body(omp_get_thread_num(), nt);
    }
    return;
  }
#endif
  BodyTeam alone(1);
  body(0, 1);
}

// Inside a parallel() body: waits until every thread of the body's team has arrived (nothing
// to wait for in a body run directly).
inline void barrier() {
#ifdef _OPENMP
  if (body_team() > 1) {
#pragma omp barrier
  }
#endif
}

// body(i, t) for i in [0, n) on a team of `threads`, handed out `chunk` items at a time to
// whichever thread t is free (schedule(dynamic)): for items of uneven cost.
template <class Body>
inline void parallel_for_dynamic(int threads, int64_t n, int chunk, Body&& body) {
#ifdef _OPENMP
  if (threads > 1 && n > 1) {
#pragma omp parallel num_threads(threads)
    {
      const int t = omp_get_thread_num();
#pragma omp for schedule(dynamic, chunk)
      for (int64_t i = 0; i < n; ++i) body(i, t);
    }
    return;
  }
#endif
  for (int64_t i = 0; i < n; ++i) body(i, 0);
}

// body(i) for i in [0, n), split into contiguous ranges (schedule(static)).
template <class Body>
inline void parallel_for(int threads, int64_t n, Body&& body) {
  if (n <= 0) return;
  if (threads > n) threads = int(n);
  parallel(threads, [&](int t, int nt) {
    const int64_t i1 = n * (t + 1) / nt;
    for (int64_t i = n * t / nt; i < i1; ++i) body(i);
  });
}

}  // namespace kern
}  // namespace mmism
