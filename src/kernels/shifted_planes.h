// Internal: a grouped 3x3 conv, stride 1, zero padding 1, on "shifted planes" (RegNet's f.b on
// the small maps of stages 3-4, inside bottleneck_groups). Each input channel is stored as three
// planes of h + 2 rows x w: the input shifted by kx - 1 columns (zeros shifted in), with a zero
// row above and below. The input of tap (ky, kx) for output pixel p = y * w + x is then plane kx
// at p + ky * w, so consecutive output pixels read one contiguous vector whatever w is.
//
// Why: the channel tiles (conv2d_blocked.cpp) broadcast every input value, 25 loads for 24 FMAs,
// and transpose their output into the planes; here a register tile of 8 output channels x 3
// packets of pixels loads 3 vectors and broadcasts 8 weights per 24 FMAs and is stored straight
// into the output planes. Bit for bit the channel tiles: every output starts from its bias and
// adds the (ci, ky, kx) products in the same order.
#pragma once
#include <cstdint>

#include "src/kernels/conv2d.h"

namespace mmism {
namespace shifted {

// Whether conv() computes s: 3x3, stride 1, zero padding 1, no dilation, groups of whole
// 8-channel blocks of output channels, on the blocked path's weights.
bool supports(const Conv2d::Spec& s);

// Floats of one of a channel's three planes (rounded up to 16, so planes stay 64-byte aligned).
int64_t plane_floats(int h, int w);
// The first interior value of channel ch's centre plane: where that channel's h x w input
// goes (rows of w, consecutive); channels are 3 * plane_floats(h, w) floats apart.
inline float* interior(float* planes, int ch, int h, int w) {
  return planes + (3 * int64_t(ch) + 1) * plane_floats(h, w) + w;
}
// Builds channel ch's outer planes and the zero rows around its interior (written before).
void complete(float* planes, int ch, int h, int w);

// Output channels of groups [g0, g1) at all h * w pixels (h * w >= one packet) into out
// (output channel 0; planes out_plane floats apart, rows of w), from planes of s.in_c channels
// built as above; packed_weight and bias as Conv2d keeps them. Single-threaded.
void conv(const Conv2d::Spec& s, const float* packed_weight, const float* bias, const float* planes,
          int h, int w, float* out, int64_t out_plane, int g0, int g1);

}  // namespace shifted
}  // namespace mmism
