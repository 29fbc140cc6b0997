// Spatial subsampling of CHW activations: the input a strided 1x1 projection shortcut sees.
#pragma once
#include "src/runtime/tensor.h"

namespace mmism {

// dst[c][i][j] = src[c][stride * i][stride * j] for dst's shape (dst.c == src.c, and
// stride * (dst.h - 1) < src.h, stride * (dst.w - 1) < src.w; std::invalid_argument otherwise).
// Split over channels on `threads`.
void subsample(ConstCHW src, int stride, CHW dst, int threads);

}  // namespace mmism
