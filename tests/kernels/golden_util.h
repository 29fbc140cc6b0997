// Shared helpers of the kernel tests: golden loading and the tolerance check.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "src/runtime/npy.h"
#include "src/runtime/tensor.h"

namespace mmism::kernel_test {

inline std::string golden_path(const std::string& name) {
  return std::string(MMISM_GOLDEN_DIR) + "/kernels/" + name + ".npy";
}
inline Tensor golden(const std::string& name) { return read_npy_tensor(golden_path(name)); }
inline std::vector<float> golden_vec(const std::string& name) {
  return read_npy(golden_path(name)).to_float();
}

// An output buffer pre-filled with NaN, so an element the kernel never writes fails the check.
inline Tensor nan_tensor(const Shape& s) {
  Tensor t(s);
  t.fill(std::numeric_limits<float>::quiet_NaN());
  return t;
}

// max|ref - ours| <= rel * max(1, max|ref|); NaN in ours always fails. The default rel is the
// project bound; callers that pass a larger one justify it next to the call.
inline ::testing::AssertionResult close_to(const float* ref, const float* ours, int64_t n,
                                           double rel = 1e-4) {
  double max_ref = 0, max_err = 0;
  int64_t worst = -1;
  for (int64_t i = 0; i < n; ++i) {
    max_ref = std::max(max_ref, double(std::fabs(ref[i])));
    const double e = std::fabs(double(ref[i]) - double(ours[i]));
    if (!(e <= max_err)) {  // also catches NaN
      max_err = std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
      worst = i;
      if (std::isnan(e)) break;
    }
  }
  const double bound = rel * std::max(1.0, max_ref);
  if (max_err <= bound) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max|ref-ours| = " << max_err << " > bound " << bound << " at flat index " << worst
         << " (ref " << ref[worst] << ", ours " << ours[worst] << ", n " << n << ")";
}
inline ::testing::AssertionResult close_to(const Tensor& ref, const float* ours, double rel = 1e-4) {
  return close_to(ref.data(), ours, ref.numel(), rel);
}

// A golden that is all zeros would let a kernel that writes zeros pass: refuse it.
inline bool nontrivial(const Tensor& ref) {
  for (int64_t i = 0; i < ref.numel(); ++i)
    if (std::fabs(ref[i]) > 1e-3f) return true;
  return false;
}

}  // namespace mmism::kernel_test
