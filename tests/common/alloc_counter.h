// Counts heap allocations on every thread while a scope is open. Linking alloc_counter.cpp into
// a test binary interposes glibc's malloc family, so std containers, operator new, Eigen's heap
// blocks and libgomp's team structures are all seen. MMISM_TRACE_ALLOC=1 prints a backtrace of
// the first allocations counted.
#pragma once

namespace mmism::test {

void alloc_count_start();  // resets the count and starts counting
long alloc_count_stop();   // stops counting; returns the allocations seen since start

}  // namespace mmism::test
