// Internal: register-tiled 1x1 convolution (a GEMM out = W * X + bias with X and out
// row-major, channels x columns), with bias and activation applied in registers. No packing of
// X: each step loads V packets of one input row and broadcasts 8 weights, so it is a
// packing-free GEMM for the channel counts of pointwise convs and shared MLPs.
#pragma once
#include <cstddef>
#include <cstdint>

#include "src/kernels/activation.h"

namespace mmism {
namespace pointwise {

constexpr int kOcb = 8;  // output channels per register tile

// Packs W [out_c][in_c] (one group) as [out_c/8 rounded up][in_c][8], zero-padded.
void pack(const float* w, int out_c, int in_c, float* packed);
size_t packed_floats(int out_c, int in_c);

// Columns [c0, c1) of out (out_c x ldo) = act(W x + bias [+ residual]), single-threaded (the
// residual as in run(); its column c0 at residual[c0]).
void run_columns(const float* packed, const float* bias, int out_c, int in_c, const float* x,
                 int64_t ldx, float* out, int64_t ldo, int64_t c0, int64_t c1, Act act,
                 const float* residual = nullptr, int64_t ldr = 0);

// Output channels [oc0, oc1) (oc0 a multiple of kOcb) of all n columns: run_columns() for one
// thread's share of the channels.
void run_channels(const float* packed, const float* bias, int out_c, int in_c, const float* x, int64_t ldx,
                  float* out, int64_t ldo, int64_t n, int oc0, int oc1, Act act,
                  const float* residual = nullptr, int64_t ldr = 0);

// Whole product over n columns, split over threads by column ranges. With a residual
// (out_c x ldr, same columns): out = act(W x + bias + residual), added in registers before the
// activation (ResNet-style blocks: no separate add pass).
void run(const float* packed, const float* bias, int out_c, int in_c, const float* x, int64_t ldx,
         float* out, int64_t ldo, int64_t n, Act act, int threads, const float* residual = nullptr,
         int64_t ldr = 0);

}  // namespace pointwise
}  // namespace mmism
