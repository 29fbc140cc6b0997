// A ResNeXt bottleneck block (RegNet's ResBottleneckBlock, backbones/regnet.h) computed by bands
// of output rows, each band on one thread from f.a to f.c: f.a's 1x1 for the input rows the band
// needs, into zero-padded rows; f.b's grouped 3x3 on them (channel tiles); then f.c's 1x1 on the
// band, over [f.b output ‖ strided block input] with a projection, or with the residual added.
// Run layer by layer on a large map, each conv streamed its input and output through memory and
// f.b first copied all of f.a's output into padded planes; here a band's intermediates stay in
// L2 and one team runs the whole block. Bit for bit the layer-by-layer result (the same kernels'
// tiles, summing in the same order).
#pragma once
#include <cstddef>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"

namespace mmism {

// The block's convs: a (1x1, in -> w), b (3x3 grouped, stride 1 or 2, w -> w), c (1x1; with
// `proj` over the w + in stacked channels, else w -> in with the residual added).
struct BottleneckConvs {
  const Conv2d* a = nullptr;
  const Conv2d* b = nullptr;
  const Conv2d* c = nullptr;
  bool proj = false;
};

// Whether bottleneck_rows() computes this block on an in_h x in_w input: the shapes above, zero
// padding 1, and f.b on the channel tiles its own run() would choose.
bool bottleneck_rows_supports(const BottleneckConvs& blk, int in_h, int in_w);
// Scratch floats one thread needs; bottleneck_rows() runs as many threads as fit in its scratch.
size_t bottleneck_rows_thread_floats(const BottleneckConvs& blk, int in_h, int in_w);

// out = the block applied to x (x: in x in_h x in_w, out: its output shape, not overlapping x).
// scratch_floats >= bottleneck_rows_thread_floats(); std::invalid_argument when unsupported.
void bottleneck_rows(const BottleneckConvs& blk, ConstCHW x, CHW out, float* scratch,
                     size_t scratch_floats, int threads);

}  // namespace mmism
