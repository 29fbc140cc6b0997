// Activations in place; the loops are simple enough for GCC to vectorise except the exp calls.
#include "kernels/activation.h"

#include <cmath>

namespace mmism {

namespace {
template <typename F>
void for_each(float* x, int64_t n, int threads, F f) {
  // Threading pays only for large maps.
  const bool par = threads > 1 && n >= (int64_t(1) << 15);
#pragma omp parallel for num_threads(threads) schedule(static) if (par)
  for (int64_t i = 0; i < n; ++i) x[i] = f(x[i]);
}
}  // namespace

void apply_act(Act act, float* x, int64_t n, int threads) {
  switch (act) {
    case Act::None:
      return;
    case Act::ReLU:
      for_each(x, n, threads, [](float v) { return v > 0.f ? v : 0.f; });
      return;
    case Act::ELU:  // alpha = 1, as nn.ELU()
      for_each(x, n, threads, [](float v) { return v > 0.f ? v : std::expm1(v); });
      return;
    case Act::SiLU:
      for_each(x, n, threads, [](float v) { return v / (1.f + std::exp(-v)); });
      return;
    case Act::Sigmoid:
      for_each(x, n, threads, [](float v) { return 1.f / (1.f + std::exp(-v)); });
      return;
  }
}

}  // namespace mmism
