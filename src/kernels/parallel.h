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

inline int thread_index() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int team_size() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

}  // namespace kern
}  // namespace mmism
