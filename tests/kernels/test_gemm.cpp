// gemm() against a double-precision triple loop: odd sizes, leading dimensions larger than the
// row length, accumulate, 1 and 2 threads.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "src/kernels/gemm.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {

TEST(KernelsGemm, MatchesDoubleReference) {
  std::mt19937 rng(7);
  std::normal_distribution<float> nd;
  struct Sz { int M, N, K; };
  for (Sz s : {Sz{1, 1, 1}, Sz{7, 13, 5}, Sz{64, 3072, 288}, Sz{400, 48, 400}, Sz{33, 517, 129},
               Sz{5, 9, 0}}) {
    SCOPED_TRACE(std::to_string(s.M) + "x" + std::to_string(s.N) + "x" + std::to_string(s.K));
    const int lda = s.K + 3, ldb = s.N + 1, ldc = s.N + 2;
    std::vector<float> A(size_t(s.M) * lda), B(size_t(std::max(s.K, 1)) * ldb), C0(size_t(s.M) * ldc);
    for (float& v : A) v = nd(rng);
    for (float& v : B) v = nd(rng);
    for (float& v : C0) v = nd(rng);
    for (bool acc : {false, true}) {
      std::vector<float> ref(size_t(s.M) * s.N);
      for (int i = 0; i < s.M; ++i)
        for (int j = 0; j < s.N; ++j) {
          double sum = acc ? C0[size_t(i) * ldc + j] : 0.0;
          for (int k = 0; k < s.K; ++k) sum += double(A[size_t(i) * lda + k]) * B[size_t(k) * ldb + j];
          ref[size_t(i) * s.N + j] = float(sum);
        }
      for (int threads : {1, 2}) {
        std::vector<float> C = C0;
        gemm(s.M, s.N, s.K, A.data(), lda, B.data(), ldb, C.data(), ldc, acc, threads);
        std::vector<float> got(size_t(s.M) * s.N);
        for (int i = 0; i < s.M; ++i)
          for (int j = 0; j < s.N; ++j) got[size_t(i) * s.N + j] = C[size_t(i) * ldc + j];
        // Sums of K unit-normal products: max|ref| grows like sqrt(K) and the float32
        // rounding like sqrt(K)·eps·sqrt(K), so the default relative bound holds up to K ~ 1e4.
        EXPECT_TRUE(kernel_test::close_to(ref.data(), got.data(), int64_t(ref.size())))
            << "accumulate " << acc << ", threads " << threads;
        for (int i = 0; i < s.M; ++i)  // padding columns of C untouched
          for (int j = s.N; j < ldc; ++j) ASSERT_EQ(C[size_t(i) * ldc + j], C0[size_t(i) * ldc + j]);
      }
    }
  }
}

}  // namespace
}  // namespace mmism
