// Max pooling (padding never wins: padded cells are -inf), as F.max_pool2d.
#pragma once
#include "src/runtime/tensor.h"

namespace mmism {

int pool_out_size(int in, int k, int stride, int pad);  // floor mode
void max_pool2d(ConstCHW in, CHW out, int k, int stride, int pad, int threads);

}  // namespace mmism
