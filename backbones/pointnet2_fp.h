// PointNet++ feature propagation as VoteNet's PointnetFPModule: 3-NN inverse-distance
// interpolation of the known points' features onto the unknown points, the unknown points' own
// features concatenated after them, then a shared MLP of ConvBNReLU layers (2 here).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct FPSpec {
  int known_c = 0, unknown_c = 0;  // feature channels of the known / unknown points
  int c1 = 0, c2 = 0;              // MLP: known_c + unknown_c -> c1 -> c2
  int num_unknown = 0, num_known = 0;
};

// Module protocol (CONTRIBUTING.md, "Adding a layer"), as the 2D modules: the point counts are
// shapes fixed at construction, plan(Work&) sizes everything, and the Work holds nothing per
// thread (threads split the unknown rows), so plan() takes no thread count. The Work owns all
// its buffers (no caller scratch). Timed by the caller with gflop().
class FeaturePropagation {
 public:
  struct Work {
    std::vector<int32_t> idx;         // num_unknown x 3
    std::vector<float> dist, weight;  // num_unknown x 3
    Tensor x;                         // num_unknown x in_pad: the interpolated features
    Tensor h;                         // num_unknown x c1_pad
    Tensor out;                       // num_unknown x c2_pad
    Tensor nn_scratch;
  };

  FeaturePropagation() = default;
  // prefix e.g. "backbone_pc.fp1" (keys prefix.mlp.layer{0,1}). Throws WeightsError naming a
  // missing or mis-shaped tensor.
  FeaturePropagation(const WeightsFile& w, const std::string& prefix, const FPSpec& spec);
  const FPSpec& spec() const { return spec_; }
  int out_ld() const { return l2_.out_padded(); }
  int out_c() const { return l2_.out(); }
  void plan(Work& work) const;
  double gflop() const { return (l1_.flops(spec_.num_unknown) + l2_.flops(spec_.num_unknown)) * 1e-9; }
  // Features point-major (unknown_feat row stride ldu, known_feat ldk). Result in work.out.
  void run(const float* unknown_xyz, const float* known_xyz, const float* unknown_feat, int64_t ldu,
           const float* known_feat, int64_t ldk, Work& work, int threads) const;
  // Row-split form: prepare() once (known points), then run_rows() for any ranges of unknown
  // rows, concurrently for disjoint ranges. ms (optional) += interpolation, mlp.
  void prepare(const float* known_xyz, Work& work) const;
  void run_rows(const float* unknown_xyz, const float* unknown_feat, int64_t ldu, const float* known_feat,
                int64_t ldk, Work& work, int r0, int r1, double* ms) const;

 private:
  FPSpec spec_;
  int in_pad_ = 0;
  PointLinear l1_, l2_;
};

}  // namespace mmism
