// A ResNeXt bottleneck block (RegNet's ResBottleneckBlock, backbones/regnet.h) as one kernel on
// one team, instead of four layers each with its own team: f.a (1x1) -> f.b (3x3 grouped, on
// channel tiles) -> f.c (1x1 over [f.b output ‖ strided block input] with a projection, or
// with the residual added). Bit for bit the layer-by-layer block (the same kernels' tiles,
// summing in the same order). Two schedules:
//
// - bottleneck_rows(), large maps: bands of output rows, each band on one thread from f.a to
//   f.c. Layer by layer, each conv streamed its input and output through memory and f.b first
//   copied all of f.a's output into padded planes; here f.a writes a band's rows into f.b's
//   padded rows and the band's intermediates stay in L2.
// - bottleneck_groups(), small maps: each thread takes a share of f.b's groups for f.a and
//   f.b (a group reads only its own 16 f.a channels, so no thread waits for another), then of
//   f.c's output channels; one barrier between them. Layer by layer it took four teams and a
//   barrier, and the column split of the 1x1s made every thread read every weight.
#pragma once
#include <cstddef>
#include <cstdint>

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

// Whether the kernels below compute this block on an in_h x in_w input: the shapes above, zero
// padding 1, and f.b on the channel tiles its own run() would choose.
bool bottleneck_supports(const BottleneckConvs& blk, int in_h, int in_w);
// std::invalid_argument naming `who` unless bottleneck_supports() and x, out fit the block.
void bottleneck_check(const BottleneckConvs& blk, ConstCHW x, CHW out, const char* who);

// The block's sizes, which both schedules plan their buffers from.
struct BottleneckDims {
  int H = 0, W = 0, oh = 0, ow = 0;  // input and output map
  int wb = 0, cin = 0, kc = 0;       // f.a output channels, block input channels, f.c input channels
  int wp = 0;                        // f.b's zero-padded row width
  BottleneckDims(const BottleneckConvs& blk, int in_h, int in_w);
  // Floats of a buffer plane of n values, rounded up to 16 (planes start 64-byte aligned).
  static int64_t plane(int64_t n) { return (n + 15) / 16 * 16; }
};

// Scratch floats one thread needs; bottleneck_rows() runs as many threads as fit in its scratch.
size_t bottleneck_rows_thread_floats(const BottleneckConvs& blk, int in_h, int in_w);
// out = the block applied to x (x: in x in_h x in_w, out: its output shape, not overlapping x).
// scratch_floats >= bottleneck_rows_thread_floats(); std::invalid_argument when unsupported or
// in_w or out_w is below one packet (16 floats at most). Thread t's buffer starts at
// scratch + t * thread_stride (0: the buffer's own size; else a multiple of 16 at least that):
// a caller that runs several blocks gives them one stride, so that each thread writes the same
// cache lines in every block instead of lines another core wrote last.
void bottleneck_rows(const BottleneckConvs& blk, ConstCHW x, CHW out, float* scratch,
                     size_t scratch_floats, int threads, size_t thread_stride = 0);

// Scratch floats (for any number of threads) and the block, as bottleneck_rows().
size_t bottleneck_groups_floats(const BottleneckConvs& blk, int in_h, int in_w);
void bottleneck_groups(const BottleneckConvs& blk, ConstCHW x, CHW out, float* scratch,
                       size_t scratch_floats, int threads);

// One block of a chain: its convs, input and output.
struct BottleneckStep {
  BottleneckConvs convs;
  ConstCHW x;
  CHW out;
};
// steps[0 .. n) one after another, each as bottleneck_groups() (a step may read the outputs of
// the steps before; scratch_floats >= every step's bottleneck_groups_floats()), in one parallel
// region with a barrier between blocks instead of a fork and join: RegNet's stages 3-4 (7 and
// 12 blocks) on one team each, every thread on the same share of the groups and of the output
// channels in every block. The team is the smallest any block would take alone.
void bottleneck_groups_chain(const BottleneckStep* steps, int n, float* scratch, size_t scratch_floats,
                             int threads);

}  // namespace mmism
