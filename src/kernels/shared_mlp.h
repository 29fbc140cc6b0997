// PointNet-style shared MLP: a chain of 1x1 convolutions (Conv1d / Conv2d(k=1), BN folded,
// activation fused) applied to every column of a C x N map. Runs column tile by column tile so
// the intermediate activations stay in L1/L2 instead of streaming through memory layer by
// layer; optionally ends with a max over each group of consecutive columns (the PointNet++ SA
// max-pool over nsample). Same arithmetic as running the layers as Conv2d one after another.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/activation.h"
#include "kernels/conv2d.h"
#include "runtime/tensor.h"

namespace mmism {

class SharedMlp {
 public:
  struct Layer {
    int in_c = 0, out_c = 0;
    std::vector<float> weight;  // out_c x in_c (torch Conv1d/Conv2d layout, k = 1)
    std::vector<float> bias;    // out_c or empty
    const BatchNormParams* bn = nullptr;  // optional, folded at construction (not kept)
    Act act = Act::None;
  };
  SharedMlp() = default;
  // Throws std::invalid_argument if sizes are inconsistent or layer i's out_c != layer i+1's in_c.
  explicit SharedMlp(const std::vector<Layer>& layers);

  int in_c() const;
  int out_c() const;
  int num_layers() const { return int(layers_.size()); }
  double flops(int64_t n) const;  // 2 * MACs over n columns
  // Per-thread tile buffers: depends on the thread count, not on n.
  size_t scratch_floats(int threads) const;
  // in: in_c x h x w (n = h*w columns); out: out_c x h x w. out must not alias in.
  void run(ConstCHW in, CHW out, float* scratch, int threads) const;
  // Max over each run of `group` consecutive columns of the last layer's output; out holds
  // out_c x (n / group) values (out.h * out.w == n / group; n % group == 0).
  void run_max(ConstCHW in, int group, CHW out, float* scratch, int threads) const;

 private:
  struct Packed {
    int in_c, out_c;
    Act act;
    std::vector<float> w, b;  // w in the pointwise kernel's packed layout
  };
  void run_impl(ConstCHW in, int group, CHW out, float* scratch, int threads) const;
  std::vector<Packed> layers_;
  int max_c_ = 0;
};

}  // namespace mmism
