// Max pooling as F.max_pool2d (floor mode): padded cells never win because they are skipped.
#include "src/kernels/pool.h"
#include "src/runtime/parallel.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mmism {

int pool_out_size(int in, int k, int stride, int pad) {
  if (k <= 0 || stride <= 0 || pad < 0)
    throw std::invalid_argument("max_pool2d: kernel, stride must be positive and pad >= 0");
  return (in + 2 * pad - k) / stride + 1;
}

void max_pool2d(ConstCHW in, CHW out, int k, int stride, int pad, int threads) {
  if (2 * pad > k)
    throw std::invalid_argument("max_pool2d: pad should be at most half of kernel size");
  const int oh = pool_out_size(in.h, k, stride, pad), ow = pool_out_size(in.w, k, stride, pad);
  if (out.c != in.c || out.h != oh || out.w != ow)
    throw std::invalid_argument("max_pool2d: output view is " + std::to_string(out.c) + "x" +
                                std::to_string(out.h) + "x" + std::to_string(out.w) +
                                ", expected " + std::to_string(in.c) + "x" + std::to_string(oh) +
                                "x" + std::to_string(ow));
  const int H = in.h, W = in.w;
  kern::parallel_for(in.numel() >= kern::kParallelMinElems ? threads : 1, in.c, [&](int64_t c) {
    const float* ip = in.channel(c);
    float* op = out.channel(c);
    for (int oy = 0; oy < oh; ++oy) {
      const int y0 = std::max(0, oy * stride - pad), y1 = std::min(H, oy * stride - pad + k);
      for (int ox = 0; ox < ow; ++ox) {
        const int x0 = std::max(0, ox * stride - pad), x1 = std::min(W, ox * stride - pad + k);
        float m = -INFINITY;
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) {
            const float v = ip[size_t(y) * W + x];
            if (v > m || std::isnan(v)) m = v;  // torch propagates NaN
          }
        op[size_t(oy) * ow + ox] = m;
      }
    }
  });
}

}  // namespace mmism
