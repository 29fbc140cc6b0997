// GEMM on Eigen's single-threaded kernel; the threads split C into independent blocks, so no
// Eigen thread state is touched (EIGEN_DONT_PARALLELIZE is defined for the core).
// Eigen's product expression takes its packing buffers from the heap once they pass
// EIGEN_STACK_ALLOCATION_LIMIT (any conv-sized GEMM), so gemm() calls Eigen's blocked kernel
// (general_matrix_matrix_product, the same code the expression runs) with packing buffers kept
// per thread: they grow on the first call of a size and are reused after that, so repeated
// calls allocate nothing.
#include "src/kernels/gemm.h"

#include <algorithm>
#include <cstring>
#include <memory>

// GCC 12 flags uninitialised lanes inside Eigen's AVX-512 GEBP intrinsics (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>

#include "src/runtime/parallel.h"

namespace mmism {
namespace {

using Eigen::Index;
namespace ei = Eigen::internal;

// This thread's packing buffer, grown (never shrunk) to at least n floats, 64-byte aligned.
float* thread_buffer(size_t n) {
  struct Buffer {
    std::unique_ptr<float[]> mem;
    size_t cap = 0;  // floats usable from the aligned start
    float* start = nullptr;
  };
  thread_local Buffer b;
  if (b.cap < n) {
    const size_t want = std::max(n, b.cap * 2) + 16;
    b.mem.reset(new float[want]);
    b.start = reinterpret_cast<float*>((reinterpret_cast<uintptr_t>(b.mem.get()) + 63) & ~uintptr_t(63));
    b.cap = want - 16;
  }
  return b.start;
}

// Eigen's blocking sizes for one single-threaded row-major product (as its product expression
// computes them), with the packing buffers in thread_buffer().
class ThreadBlocking : public ei::level3_blocking<float, float> {
 public:
  ThreadBlocking(Index M, Index N, Index K) {
    // Row-major C = A B runs as the column-major C^T = B^T A^T: Eigen's "rows" are our N.
    m_mc = N;
    m_nc = M;
    m_kc = K;
    ei::computeProductBlockingSizes<float, float, 1, Index>(m_kc, m_mc, m_nc, Index(1));
    const size_t a = size_t(m_mc) * m_kc, b = size_t(m_kc) * m_nc;
    const size_t a_pad = (a + 15) / 16 * 16;  // keep blockB 64-byte aligned
    m_blockA = thread_buffer(a_pad + b);
    m_blockB = m_blockA + a_pad;
  }
};

void gemm_block(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C,
                int ldc, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  if (!accumulate)
    for (int i = 0; i < M; ++i) std::memset(C + int64_t(i) * ldc, 0, sizeof(float) * size_t(N));
  if (K <= 0) return;
  ThreadBlocking blocking(M, N, K);
  ei::general_matrix_matrix_product<Index, float, Eigen::RowMajor, false, float, Eigen::RowMajor, false,
                                    Eigen::RowMajor, 1>::run(M, N, K, A, lda, B, ldb, C, 1, ldc, 1.f,
                                                             blocking);
}

}  // namespace

void gemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, float* C, int ldc,
          bool accumulate, int threads) {
  if (M <= 0 || N <= 0) return;
  // Below ~2 MFLOP a thread team costs more than it saves.
  const double work = 2.0 * M * N * std::max(K, 1);
  if (threads <= 1 || work < 2 * kern::kParallelMinFlops) {
    gemm_block(M, N, K, A, lda, B, ldb, C, ldc, accumulate);
    return;
  }
  // Split the larger of N (columns, kept a multiple of 16 for the packed panels) and M.
  const bool split_n = N >= M;
  kern::parallel(threads, [&](int t, int nt) {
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
  });
}

}  // namespace mmism
