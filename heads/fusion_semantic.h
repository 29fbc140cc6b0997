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

// The sampled class probabilities of n upright points, written point-major at out + i*ldo.
void sample_semantics(const float* xyz, int n, ConstCHW prob, const PinholeK& K,
                      const UprightFrame& frame, float* out, int64_t ldo);

// Module protocol (CONTRIBUTING.md, "Adding a layer"), as the 2D modules: the seed count is a
// shape fixed at construction, plan(Work&) sizes everything, and the Work holds nothing per
// thread (threads split the seeds), so plan() takes no thread count. The Work owns all its
// buffers (no caller scratch). Timed by the caller with gflop() (the conv only; Detector3D
// times it inside "fp2+fusion+vgen").
class SemanticFusion {
 public:
  struct Work {
    Tensor sem;  // num_seeds x sem_pad: the sampled classes (the conv reads [seed || sem])
    Tensor out;  // num_seeds x out_pad
  };

  SemanticFusion() = default;
  // seed_c seed channels + sem_c classes -> seed_c. Throws WeightsError naming a missing or
  // mis-shaped tensor.
  SemanticFusion(const WeightsFile& w, const std::string& prefix, int seed_c, int sem_c, int num_seeds);
  int sem_c() const { return sem_c_; }
  int out_ld() const { return conv_.out_padded(); }
  void plan(Work& work) const;
  double gflop() const { return conv_.flops(n_) * 1e-9; }
  // seed_xyz: num_seeds x 3 (upright), seed_feat: num_seeds x seed_c point-major (row stride
  // ld), prob: the seg head's softmax. Result in work.out.
  void run(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob, const PinholeK& K,
           const UprightFrame& frame, Work& work, int threads) const;
  // Rows [r0, r1) only (disjoint ranges may run concurrently); ms (optional) += sample, mlp.
  void run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, ConstCHW prob,
                const PinholeK& K, const UprightFrame& frame, Work& work, int r0, int r1,
                double* ms) const;

 private:
  int seed_c_ = 0, sem_c_ = 0, sem_pad_ = 0, n_ = 0;
  PointLinear conv_;
};

}  // namespace mmism
