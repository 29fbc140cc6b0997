// GEMM on Eigen's single-threaded kernel; the threads split C into independent blocks, so no
// Eigen thread state is touched (EIGEN_DONT_PARALLELIZE is defined for the core).
#include "kernels/gemm.h"

#include <algorithm>

// GCC 12 flags uninitialised lanes inside Eigen's AVX-512 GEBP intrinsics (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>

#include "kernels/parallel.h"

namespace mmism {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMat, Eigen::Unaligned, Eigen::OuterStride<>>;
using Map = Eigen::Map<RowMat, Eigen::Unaligned, Eigen::OuterStride<>>;

void gemm_block(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C,
                int ldc, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  Map c(C, M, N, Eigen::OuterStride<>(ldc));
  if (K <= 0) {
    if (!accumulate) c.setZero();
    return;
  }
  ConstMap a(A, M, K, Eigen::OuterStride<>(lda));
  ConstMap b(B, K, N, Eigen::OuterStride<>(ldb));
  if (accumulate)
    c.noalias() += a * b;
  else
    c.noalias() = a * b;
}

}  // namespace

void gemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
          bool accumulate, int threads) {
  if (M <= 0 || N <= 0) return;
  // Below ~2 MFLOP a thread team costs more than it saves.
  const double work = 2.0 * M * N * std::max(K, 1);
  if (threads <= 1 || work < 2e6) {
    gemm_block(M, N, K, A, lda, B, ldb, C, ldc, accumulate);
    return;
  }
  // Split the larger of N (columns, kept a multiple of 16 for the packed panels) and M.
  const bool split_n = N >= M;
#pragma omp parallel num_threads(kern::team(threads))
  {
    const int nt = kern::team_size(), t = kern::thread_index();
    if (split_n) {
      int chunk = (N + nt - 1) / nt;
      chunk = (chunk + 15) / 16 * 16;
      const int n0 = std::min(N, t * chunk), n1 = std::min(N, n0 + chunk);
      gemm_block(M, n1 - n0, K, A, lda, B + n0, ldb, C + n0, ldc, accumulate);
    } else {
      int chunk = (M + nt - 1) / nt;
      chunk = (chunk + 7) / 8 * 8;
      const int m0 = std::min(M, t * chunk), m1 = std::min(M, m0 + chunk);
      gemm_block(m1 - m0, N, K, A + int64_t(m0) * lda, lda, B, ldb, C + int64_t(m0) * ldc, ldc,
                 accumulate);
    }
  }
}

}  // namespace mmism
