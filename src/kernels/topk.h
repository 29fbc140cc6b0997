// Top-k of n values, largest first; ties broken by lower index first (CenterNet decoding).
#pragma once
#include <cstdint>
#include <vector>

namespace mmism {

// Writes k indices and values (k <= n). Uses only the caller's buffers: idx must hold k, and
// scratch must hold n ints (reused between calls).
void topk(const float* values, int n, int k, int* idx, float* vals, int* scratch);

}  // namespace mmism
