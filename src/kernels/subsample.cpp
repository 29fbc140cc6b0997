// Spatial subsampling, see subsample.h. A kernel (not a loop in the caller) so that it runs at
// the dispatched ISA, where the stride-2 row copy vectorises to shuffles, and on the team.
#include "src/kernels/subsample.h"

#include <stdexcept>
#include <string>

#include "src/runtime/parallel.h"

namespace mmism {

void subsample(ConstCHW src, int stride, CHW dst, int threads) {
  if (stride < 1 || dst.c != src.c || dst.h < 1 || dst.w < 1 ||
      int64_t(stride) * (dst.h - 1) >= src.h || int64_t(stride) * (dst.w - 1) >= src.w)
    throw std::invalid_argument("subsample: " + std::to_string(src.c) + "x" + std::to_string(src.h) +
                                "x" + std::to_string(src.w) + " by " + std::to_string(stride) +
                                " cannot give " + std::to_string(dst.c) + "x" + std::to_string(dst.h) +
                                "x" + std::to_string(dst.w));
  const int par = dst.numel() >= kern::kParallelMinElems ? threads : 1;
  kern::parallel_for(par, dst.c, [&](int64_t c) {
    const float* sp = src.channel(int(c));
    float* dp = dst.channel(int(c));
    for (int i = 0; i < dst.h; ++i) {
      const float* row = sp + int64_t(i) * stride * src.w;
      float* drow = dp + int64_t(i) * dst.w;
      if (stride == 2) {  // constant stride: vectorises
        for (int j = 0; j < dst.w; ++j) drow[j] = row[2 * j];
      } else {
        for (int j = 0; j < dst.w; ++j) drow[j] = row[int64_t(j) * stride];
      }
    }
  });
}

}  // namespace mmism
