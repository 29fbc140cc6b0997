// BiFPN neck (docs/model.md §3): lateral 1x1 conv + BN (eps 1e-3) on C2..C5 -> P2..P5
// (64 channels), then 3 cells of fast normalised fusion. Each node is
// bn(pw(dw(swish(fuse(w, inputs))))): dw 3x3 depthwise without bias, pw 1x1 with bias, BN folded
// into pw. Fusion weights are relu-normalised once at load: w_i' = relu(w_i) / (sum relu + 1e-4).
// Inputs of a fusion that need resampling (nearest up, 3x3/2 max-pool down with padding that
// never wins) are read through the resampling in the fusion loop, so nothing is materialised.
#pragma once
#include <array>
#include <cstddef>
#include <initializer_list>
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/kernels/weighted_fusion.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class BiFPN {
 public:
  static constexpr int kLevels = 4;  // P2..P5
  static constexpr int kChannels = 64;
  static constexpr int kCells = 3;

  struct Work {
    std::array<Tensor, kLevels> pa, pb;  // level sets the cells ping-pong between
    Tensor t4, t3;                       // top-down intermediates of a cell
    Tensor fused, dw;                    // one node's fused input and depthwise output
  };

  BiFPN() = default;
  // `prefix` ends with a dot ("neck."); in_c = channels of C2..C5; h2 x w2 = size of C2 (each
  // further level halves it).
  BiFPN(const WeightsFile& w, const std::string& prefix, const std::array<int, kLevels>& in_c,
        int h2, int w2);

  int height(int level) const { return h_.at(level - 2); }  // level 2..5
  int width(int level) const { return w_.at(level - 2); }

  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // in[k] = C(k+2); out[k] = P(k+2)' of the last cell (64 x height x width).
  void run(const std::array<ConstCHW, kLevels>& in, const std::array<CHW, kLevels>& out, Work& work,
           float* scratch, int threads) const;

 private:
  struct Source {
    ConstCHW x;
    Resample how;
  };
  struct Node {
    std::vector<float> weights;  // normalised fusion weights
    Conv2d dw, pw;
  };
  struct Cell {
    // up4, up3, up2, down3, down4, down5
    std::array<Node, 6> nodes;
  };
  void run_node(const Node& n, std::initializer_list<Source> srcs, CHW out, Work& work, float* scratch,
                int threads) const;
  void run_cell(const Cell& c, const std::array<ConstCHW, kLevels>& p,
                const std::array<CHW, kLevels>& o, Work& work, float* scratch, int threads) const;

  std::array<int, kLevels> in_c_{}, h_{}, w_{};
  std::array<Conv2d, kLevels> lateral_;
  std::vector<Cell> cells_;
  size_t scratch_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
