// Helpers shared by the 2D network tests: golden files (tests/net2d/make_golden.py) and the
// docs/model.md §10 comparisons.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "src/runtime/npy.h"
#include "src/runtime/tensor.h"

namespace mmism::test {

inline std::string golden(const std::string& rel) {
  return std::string(MMISM_GOLDEN_DIR) + "/net2d/" + rel;
}
inline Tensor load(const std::string& rel) { return read_npy_tensor(golden(rel)); }

// A tensor of `shape` filled from `src` (a view of the right size).
inline Tensor zeros(const Shape& shape) {
  Tensor t(shape);
  t.fill(0.f);
  return t;
}

// §10 stage bound: max|ref - ours| <= rel * max(1, max|ref|), over the same number of values.
inline ::testing::AssertionResult close(const Tensor& ref, const float* ours, int64_t n,
                                        const std::string& what, double rel = 1e-4) {
  if (ref.numel() != n)
    return ::testing::AssertionFailure() << what << ": " << n << " values, reference has "
                                         << ref.numel() << " " << shape_str(ref.shape());
  double max_ref = 0, max_err = 0;
  int64_t at = 0;
  for (int64_t i = 0; i < n; ++i) {
    max_ref = std::max(max_ref, double(std::fabs(ref[i])));
    const double e = std::fabs(double(ref[i]) - double(ours[i]));
    if (!(e <= max_err)) {  // also catches NaN
      max_err = std::isnan(e) ? INFINITY : e;
      at = i;
    }
  }
  const double bound = rel * std::max(1.0, max_ref);
  if (std::getenv("MMISM_TEST_VERBOSE"))
    std::printf("  %-40s max err %.3g (bound %.3g, max|ref| %.3g)\n", what.c_str(), max_err, bound, max_ref);
  if (max_err <= bound) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": max error " << max_err << " at " << at
                                       << " (ref " << ref[at] << ", ours " << ours[at]
                                       << ") > bound " << bound << " (max|ref| " << max_ref << ")";
}
inline ::testing::AssertionResult close(const Tensor& ref, const Tensor& ours, const std::string& what,
                                        double rel = 1e-4) {
  return close(ref, ours.data(), ours.numel(), what, rel);
}

// §10 depth bound: |ref - ours| <= rel * |ref| everywhere.
inline ::testing::AssertionResult close_relative(const Tensor& ref, const float* ours, int64_t n,
                                                 const std::string& what, double rel) {
  if (ref.numel() != n) return ::testing::AssertionFailure() << what << ": size mismatch";
  double worst = 0;
  int64_t at = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double r = std::fabs(double(ref[i]) - ours[i]) / std::max(1e-30, std::fabs(double(ref[i])));
    if (!(r <= worst)) {
      worst = std::isnan(r) ? INFINITY : r;
      at = i;
    }
  }
  if (worst <= rel) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": relative error " << worst << " at " << at
                                       << " (ref " << ref[at] << ", ours " << ours[at] << ") > " << rel;
}

// §10 labels bound: equal on at least `frac` of the pixels.
inline ::testing::AssertionResult labels_agree(const Tensor& ref, const uint8_t* ours, int64_t n,
                                               double frac = 0.999) {
  if (ref.numel() != n) return ::testing::AssertionFailure() << "labels: size mismatch";
  int64_t same = 0;
  for (int64_t i = 0; i < n; ++i) same += int64_t(ref[i]) == int64_t(ours[i]);
  const double f = double(same) / double(n);
  if (f >= frac) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "labels: " << same << " of " << n << " equal (" << f
                                       << " < " << frac << ")";
}

// §10 pose bound: detections (K x 40, CenterNet layout, input pixels) matched one to one: the
// same box within `px` at output scale and score within `score_tol`; then every joint within `px`
// at output scale and the same joint score (snapped / not snapped) within `score_tol`.
inline ::testing::AssertionResult poses_match(const Tensor& ref_det, const float* det,
                                              const Tensor& ref_js, const float* js, int K, int J,
                                              float stride, double px = 0.05,
                                              double score_tol = 1e-4) {
  const int cols = 4 + 1 + 2 * J + 1;
  if (ref_det.numel() != int64_t(K) * cols || ref_js.numel() != int64_t(K) * J)
    return ::testing::AssertionFailure() << "detections: reference has " << shape_str(ref_det.shape());
  std::vector<bool> used(K, false);
  std::ostringstream err;
  int bad = 0;
  for (int k = 0; k < K; ++k) {
    const float* r = ref_det.data() + int64_t(k) * cols;
    int best = -1;
    double best_d = INFINITY;
    for (int q = 0; q < K; ++q) {
      if (used[q]) continue;
      const float* o = det + int64_t(q) * cols;
      double d = 0;
      for (int i = 0; i < 4; ++i) d = std::max(d, std::fabs(double(r[i]) - o[i]) / stride);
      if (std::fabs(double(r[4]) - o[4]) > score_tol) continue;
      if (d < best_d) {
        best_d = d;
        best = q;
      }
    }
    if (best < 0 || best_d > px) {
      if (bad++ < 5)
        err << " ref detection " << k << " (score " << r[4] << ", box " << r[0] << "," << r[1] << ","
            << r[2] << "," << r[3] << ") unmatched;";
      continue;
    }
    used[best] = true;
    const float* o = det + int64_t(best) * cols;
    for (int j = 0; j < J; ++j) {
      const double dx = std::fabs(double(r[5 + 2 * j]) - o[5 + 2 * j]) / stride;
      const double dy = std::fabs(double(r[6 + 2 * j]) - o[6 + 2 * j]) / stride;
      const double ds = std::fabs(double(ref_js[int64_t(k) * J + j]) - js[int64_t(best) * J + j]);
      if (dx > px || dy > px || ds > score_tol) {
        if (bad++ < 5)
          err << " detection " << k << " joint " << j << ": ref (" << r[5 + 2 * j] << ","
              << r[6 + 2 * j] << " s " << ref_js[int64_t(k) * J + j] << ") ours (" << o[5 + 2 * j]
              << "," << o[6 + 2 * j] << " s " << js[int64_t(best) * J + j] << ");";
      }
    }
  }
  if (bad == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << bad << " pose mismatches:" << err.str();
}

}  // namespace mmism::test
