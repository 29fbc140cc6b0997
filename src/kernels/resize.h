// Resizing as F.interpolate: "nearest" to a size (src = floor(dst * in / out)) and bilinear
// with align_corners false or true. out gives the target size.
#pragma once
#include "src/runtime/tensor.h"

namespace mmism {

void resize_nearest(ConstCHW in, CHW out, int threads);
void resize_bilinear(ConstCHW in, CHW out, bool align_corners, int threads);
// out += bilinear(in) (align_corners=false): the accumulate form used by the seg head.
void add_resize_bilinear(ConstCHW in, CHW out, int threads);

}  // namespace mmism
