// Semantic fusion (docs/model.md §8.6, det3d.py sample_semantics / SemanticFusion): each seed
// is taken back to the camera, projected, and the 48x64 softmax of the seg head is sampled
// bilinearly with border clamp at gx = (u+0.5)/4 - 0.5, gy = (v+0.5)/4 - 0.5 (float64, NaN -> 0,
// +-inf clamped); then fusion = ConvBNReLU1d(256 + 150 -> 256, no bias) over [seed || sem].
// Keys fusion.conv.weight, fusion.bn.*.
#pragma once
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/geometry/backproject.h"
#include "src/geometry/upright_frame.h"
#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct FusionWork {
  Tensor x;    // n x in_pad: [seed || sem]
  Tensor out;  // n x out_pad
};

// The sampled class probabilities of n upright points, written point-major at out + i*ldo.
void sample_semantics(const float* xyz, int n, ConstCHW prob, const PinholeK& K,
                      const UprightFrame& frame, float* out, int64_t ldo);

class SemanticFusion {
 public:
  SemanticFusion() = default;
  SemanticFusion(const WeightsFile& w, const std::string& prefix, int seed_c, int sem_c);
  int sem_c() const { return sem_c_; }
  int out_ld() const { return conv_.out_padded(); }
  void plan(FusionWork& work, int n) const;
  double flops(int rows) const { return conv_.flops(rows); }
  // Rows [r0, r1) only (disjoint ranges may run concurrently); ms (optional) += sample, mlp.
  void run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob,
                const PinholeK& K, const UprightFrame& frame, FusionWork& work, int r0, int r1,
                double* ms) const;
  void run(const float* seed_xyz, int n, const float* seed_feat, int64_t ld, ConstCHW prob,
           const PinholeK& K, const UprightFrame& frame, FusionWork& work, int threads,
           std::vector<StageTime>* timings) const;

 private:
  int seed_c_ = 0, sem_c_ = 0, in_pad_ = 0;
  PointLinear conv_;
};

}  // namespace mmism
