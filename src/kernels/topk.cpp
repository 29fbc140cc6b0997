// Top-k with a total order (value descending, index ascending), so ties resolve to the lower
// index exactly like a stable descending sort. Selection then a sort of the k winners.
#include "src/kernels/topk.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mmism {

void topk(const float* values, int n, int k, int* idx, float* vals, int* scratch) {
  if (k < 0 || k > n)
    throw std::invalid_argument("topk: k = " + std::to_string(k) + " with n = " + std::to_string(n));
  if (k == 0) return;
  for (int i = 0; i < n; ++i) scratch[i] = i;
  // NaN is treated as the largest value (as torch.topk does).
  auto before = [values](int a, int b) {
    const float va = values[a], vb = values[b];
    const bool na = std::isnan(va), nb = std::isnan(vb);
    if (na != nb) return na;
    if (!na && va != vb) return va > vb;
    return a < b;
  };
  if (k < n) std::nth_element(scratch, scratch + (k - 1), scratch + n, before);
  std::sort(scratch, scratch + k, before);
  for (int i = 0; i < k; ++i) {
    idx[i] = scratch[i];
    vals[i] = values[scratch[i]];
  }
}

}  // namespace mmism
