// Activations in place on SIMD packets (see act_packet.h): Eigen's vectorised exp and
// logistic, never a scalar libm call.
#include "src/kernels/activation.h"

#include <algorithm>

#include "src/kernels/act_packet.h"
#include "src/runtime/parallel.h"

namespace mmism {

void apply_act(Act act, float* x, int64_t n, int threads) {
  if (act == Act::None || n <= 0) return;
  // Threading pays only for large maps; chunks keep each thread on contiguous memory.
  constexpr int64_t kChunk = 1 << 14;
  const int64_t chunks = (n + kChunk - 1) / kChunk;
  if (threads <= 1 || chunks < 2) {
    kern::bias_act_span(act, 0.f, x, n);
    return;
  }
  kern::parallel_for(threads, chunks, [&](int64_t c) {
    kern::bias_act_span(act, 0.f, x + c * kChunk, std::min(kChunk, n - c * kChunk));
  });
}

}  // namespace mmism
