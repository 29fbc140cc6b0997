#include "src/eval/depth_metrics.h"

#include <algorithm>
#include <cmath>

namespace mmism::eval {

void DepthAccumulator::add(const float* pred_m, const float* gt_m, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const double g = gt_m[i];
    if (!(g > 0) || !std::isfinite(g)) continue;
    double d = pred_m[i];
    if (!std::isfinite(d) || d < 0) d = 0;
    const double e = d - g;
    sum_abs_rel_ += std::fabs(e) / g;
    sum_sq_ += e * e;
    if (d > 0 && std::max(d / g, g / d) < 1.25) ++n_delta_;
    ++n_;
  }
}

DepthMetrics DepthAccumulator::result() const {
  DepthMetrics m;
  m.pixels = n_;
  if (n_ == 0) return m;
  m.abs_rel = sum_abs_rel_ / n_;
  m.rms = std::sqrt(sum_sq_ / n_);
  m.delta1 = static_cast<double>(n_delta_) / n_;
  return m;
}

}  // namespace mmism::eval
