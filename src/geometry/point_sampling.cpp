#include "src/geometry/point_sampling.h"

namespace mmism {

int valid_pixels(const float* depth, int h, int w, float min_depth, float max_depth, int32_t* out) {
  int m = 0;
  const int n = h * w;
  for (int i = 0; i < n; ++i) {
    const float d = depth[i];
    if (d > min_depth && d < max_depth) out[m++] = i;  // false for NaN
  }
  return m;
}

void sample_pixels(const int32_t* valid, int M, int N, int32_t* sample) {
  for (int i = 0; i < N; ++i) sample[i] = valid[int64_t(i) * M / N];
}

}  // namespace mmism
