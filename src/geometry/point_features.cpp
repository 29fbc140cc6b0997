#include "src/geometry/point_features.h"

#include <algorithm>
#include <cmath>

namespace mmism {

void colour_features(const uint8_t* rgb, const int32_t* pixels, int n, float* out, int stride) {
  for (int i = 0; i < n; ++i) {
    const uint8_t* px = rgb + int64_t(pixels[i]) * 3;
    float* o = out + int64_t(i) * stride;
    for (int c = 0; c < 3; ++c) o[c] = float(px[c]) / 255.0f - 0.5f;
  }
}

double numpy_percentile(const float* values, int n, int stride, double q_percent, double* scratch) {
  for (int i = 0; i < n; ++i) scratch[i] = values[int64_t(i) * stride];
  // numpy: q /= 100; virtual index (n-1)*q; floor / +1 neighbours clamped at the top;
  // lerp a + (b-a)*g, or b - (b-a)*(1-g) when g >= 0.5 (numpy's _lerp).
  const double q = q_percent / 100.0;
  const double vi = double(n - 1) * q;
  int64_t lo = int64_t(std::floor(vi)), hi = lo + 1;
  if (vi >= double(n - 1)) lo = hi = n - 1;
  if (vi < 0) lo = hi = 0;
  std::nth_element(scratch, scratch + lo, scratch + n);
  const double a = scratch[lo];
  double b = a;
  if (hi != lo) b = *std::min_element(scratch + lo + 1, scratch + n);
  const double g = vi - double(lo);
  const double diff = b - a;
  return g >= 0.5 ? b - diff * (1 - g) : a + diff * g;
}

void height_features(const float* z, int zstride, int n, double p, float* out, int stride) {
  for (int i = 0; i < n; ++i) out[int64_t(i) * stride] = float(double(z[int64_t(i) * zstride]) - p);
}

}  // namespace mmism
