// PointNet++ feature propagation as VoteNet's PointnetFPModule: 3-NN inverse-distance
// interpolation of the known points' features onto the unknown points, the unknown points' own
// features concatenated after them, then a shared MLP of ConvBNReLU layers (2 here).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct FPWork {
  std::vector<int32_t> idx;  // n x 3
  std::vector<float> dist, weight;  // n x 3
  Tensor x;                  // n x in_pad: [interpolated || own]
  Tensor h;                  // n x c1_pad
  Tensor out;                // n x c2_pad
  Tensor nn_scratch;
};

class FeaturePropagation {
 public:
  FeaturePropagation() = default;
  // prefix e.g. "backbone_pc.fp1" (keys prefix.mlp.layer{0,1}); known_c + unknown_c -> c1 -> c2.
  FeaturePropagation(const WeightsFile& w, const std::string& prefix, int known_c, int unknown_c,
                     int c1, int c2);
  int out_ld() const { return l2_.out_padded(); }
  int out_c() const { return l2_.out(); }
  void plan(FPWork& work, int max_unknown, int max_known) const;
  // Row-split form: prepare() once (known points), then run_rows() for any ranges of unknown
  // rows, concurrently for disjoint ranges. ms (optional) += interpolation, mlp.
  void prepare(const float* known_xyz, int m, FPWork& work) const;
  void run_rows(const float* unknown_xyz, int m, const float* unknown_feat, int64_t ldu,
                const float* known_feat, int64_t ldk, FPWork& work, int r0, int r1, double* ms) const;
  double flops(int rows) const { return l1_.flops(rows) + l2_.flops(rows); }
  // Features point-major. Result in work.out.
  void run(const float* unknown_xyz, int n, const float* known_xyz, int m, const float* unknown_feat,
           int64_t ldu, const float* known_feat, int64_t ldk, FPWork& work, int threads,
           const std::string& name, std::vector<StageTime>* timings) const;

 private:
  int known_c_ = 0, unknown_c_ = 0, in_pad_ = 0;
  PointLinear l1_, l2_;
};

}  // namespace mmism
