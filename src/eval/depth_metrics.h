// Depth metrics (Eigen et al.) over pixels with valid ground truth (g > 0), pooled over every
// pixel of every frame added: AbsRel = mean|d−g|/g, RMS = sqrt(mean (d−g)²),
// δ<1.25 = fraction with max(d/g, g/d) < 1.25. A prediction of 0 (or NaN) at a valid pixel counts
// as it is (|d−g|/g = 1, never within δ) rather than being skipped.
#pragma once
#include <cstddef>

namespace mmism::eval {

struct DepthMetrics {
  long long pixels = 0;
  double abs_rel = 0, rms = 0, delta1 = 0;
};

class DepthAccumulator {
 public:
  void add(const float* pred_m, const float* gt_m, size_t n);
  DepthMetrics result() const;
  long long pixels() const { return n_; }

 private:
  double sum_abs_rel_ = 0, sum_sq_ = 0;
  long long n_delta_ = 0, n_ = 0;
};

}  // namespace mmism::eval
