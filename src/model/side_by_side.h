// Two independent pieces of work on two threads, each on one thread: one parallel region whose
// bodies call the stages with threads = 1, so no nested team is opened (docs/performance.md,
// "The 2D heads beside the 3D branch", "The depth head beside the 2D heads").
#pragma once
#include <exception>

#include "src/runtime/parallel.h"

namespace mmism {

// Runs a() on the calling thread and b() on a second one, or both on the calling thread when
// the runtime gives no second thread (e.g. called inside an outer parallel region). An
// exception must not leave an OpenMP region: each is caught inside and rethrown after the
// join, a()'s first (the order in which the two would have run one after the other).
template <class A, class B>
void side_by_side(A&& a, B&& b) {
  std::exception_ptr error[2];
  auto guarded = [&](int i) {
    try {
      if (i == 0)
        a();
      else
        b();
    } catch (...) {
      error[i] = std::current_exception();
    }
  };
  kern::parallel(2, [&](int t, int team) {
    if (t == 0) guarded(0);
    if (t == 1 || team == 1) guarded(1);
  });
  for (const std::exception_ptr& e : error)
    if (e) std::rethrow_exception(e);
}

}  // namespace mmism
