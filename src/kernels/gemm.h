// Single-precision GEMM on Eigen: C(MxN) = A(MxK) * B(KxN) (+ C if accumulate), all row-major
// with leading dimensions lda/ldb/ldc. Work is split over `threads` (OpenMP) without any global
// Eigen thread state, so concurrent callers never interfere.
#pragma once
#include <cstdint>

namespace mmism {

void gemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
          bool accumulate, int threads);

}  // namespace mmism
