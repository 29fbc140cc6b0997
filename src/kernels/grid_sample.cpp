// Bilinear sampling with border clamp, as F.grid_sample(bilinear, border, align_corners=True)
// when the grid is the normalised form of pixel coordinates.
#include "src/kernels/grid_sample.h"
#include "src/runtime/parallel.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mmism {

void grid_sample_bilinear_border(ConstCHW in, const float* x, const float* y, int n, float* out,
                                 int threads) {
  if (in.c <= 0 || in.h <= 0 || in.w <= 0 || n < 0)
    throw std::invalid_argument("grid_sample_bilinear_border: empty input map");
  const int H = in.h, W = in.w, C = in.c;
  const int64_t P = in.plane();
  kern::parallel_for(int64_t(n) * C >= (1 << 14) ? threads : 1, n, [&](int64_t i) {
    // Clamp first (border padding), NaN goes to 0 like torch's clip_coordinates.
    float fx = std::isnan(x[i]) ? 0.f : std::min(std::max(x[i], 0.f), float(W - 1));
    float fy = std::isnan(y[i]) ? 0.f : std::min(std::max(y[i], 0.f), float(H - 1));
    const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
    const float ax = fx - float(x0), ay = fy - float(y0);
    // Neighbours past the edge have weight 0 (fx == W-1 exactly); clamp only the index.
    const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
    const float w00 = (1.f - ax) * (1.f - ay), w01 = ax * (1.f - ay);
    const float w10 = (1.f - ax) * ay, w11 = ax * ay;
    const int64_t o00 = int64_t(y0) * W + x0, o01 = int64_t(y0) * W + x1;
    const int64_t o10 = int64_t(y1) * W + x0, o11 = int64_t(y1) * W + x1;
    for (int c = 0; c < C; ++c) {
      const float* p = in.data + c * P;
      out[int64_t(c) * n + i] = p[o00] * w00 + p[o01] * w01 + p[o10] * w10 + p[o11] * w11;
    }
  });
}

}  // namespace mmism
