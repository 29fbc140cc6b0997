// The 3x3 conv that follows a nearest-x2 upsample, in phase form (heads/depth_head.h derives
// it): four 2x2 convs on the source map padded by one edge-replicated pixel, one per output
// phase (a, b), computed by output rows straight into the interleaved full-size output with the
// ELU applied there (phase_conv.cpp). No phase map is stored and re-read (at 192x256 it is
// 3.2 MB per level), and no interleave pass runs.
#pragma once
#include <cstddef>
#include <vector>

#include "src/runtime/tensor.h"

namespace mmism {

class PhaseUpConv {
 public:
  PhaseUpConv() = default;
  // weight: [4][d][in_c][2][2] (phase ab = 2a + b first), bias: [4][d]. d must be even,
  // in_c at most 1024.
  // Throws std::invalid_argument on inconsistent sizes.
  PhaseUpConv(int in_c, int d, const std::vector<float>& weight, const std::vector<float>& bias);

  int out_channels() const { return d_; }
  // For an input of (h + 2) x (w + 2), the edge-replicated x of h x w (room for 8 threads).
  size_t scratch_floats(int h, int w) const;
  double flops(int h, int w) const;  // 2 * MACs of the four phases, (h + 1) x (w + 1) each
  // in: in_c x (h + 2) x (w + 2); out: d x 2h x 2w (must not alias in). For every o, y < h,
  // x < w: out[o][2y+a][2x+b] = elu(phase_ab[o](y+a, x+b)), phase_ab the 2x2 conv ab on in
  // (bias included). (Adding onto out first, as a level with a skip conv needs, measured slower
  // here than a separate interleave pass: heads/depth_head.cpp.)
  void run(ConstCHW in, CHW out, float* scratch, int threads) const;

 private:
  int in_c_ = 0, d_ = 0;
  std::vector<float> packed_;  // weight packets, lanes alternating phases (a, 0) and (a, 1)
  std::vector<float> bias_;    // the same for the bias
};

}  // namespace mmism
