#include "backbones/pointnet2_fp.h"

#include <algorithm>
#include <cstring>

#include "backbones/pointnet2_three_nn.h"
#include "runtime/stage_timer.h"

namespace mmism {

FeaturePropagation::FeaturePropagation(const WeightsFile& w, const std::string& prefix, int known_c,
                                       int unknown_c, int c1, int c2)
    : known_c_(known_c), unknown_c_(unknown_c) {
  const int in = known_c + unknown_c;
  in_pad_ = (in + 15) / 16 * 16;
  l1_ = load_point_linear(w, prefix + ".mlp.layer0.conv", prefix + ".mlp.layer0.bn.bn", in, c1, true);
  l2_ = load_point_linear(w, prefix + ".mlp.layer1.conv", prefix + ".mlp.layer1.bn.bn", c1, c2, true);
}

void FeaturePropagation::plan(FPWork& wk, int n, int m) const {
  wk.idx.assign(size_t(n) * 3, 0);
  wk.dist.assign(size_t(n) * 3, 0.f);
  wk.weight.assign(size_t(n) * 3, 0.f);
  wk.x.resize({n, in_pad_});
  wk.x.fill(0.f);
  wk.h.resize({n, l1_.out_padded()});
  wk.h.fill(0.f);
  wk.out.resize({n, l2_.out_padded()});
  wk.out.fill(0.f);
  wk.nn_scratch.resize({int64_t(three_nn_scratch_floats(m))});
  wk.nn_scratch.fill(0.f);
}

void FeaturePropagation::run(const float* unknown_xyz, int n, const float* known_xyz, int m,
                             const float* unknown_feat, int64_t ldu, const float* known_feat,
                             int64_t ldk, FPWork& wk, int threads, const std::string& name,
                             std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  {
    auto t = timer.scope(name + ".interpolate");
    three_nn(unknown_xyz, 3, n, known_xyz, 3, m, wk.idx.data(), wk.dist.data(), wk.nn_scratch.data(),
             threads);
    interpolation_weights(wk.dist.data(), n, wk.weight.data());
    three_interpolate(known_feat, ldk, known_c_, wk.idx.data(), wk.weight.data(), n, wk.x.data(),
                      in_pad_, threads);
    for (int j = 0; j < n; ++j)
      std::memcpy(wk.x.data() + int64_t(j) * in_pad_ + known_c_, unknown_feat + j * ldu,
                  sizeof(float) * unknown_c_);
  }
  auto t = timer.scope(name + ".mlp", (l1_.flops(n) + l2_.flops(n)) * 1e-9);
  l1_.run_parallel(wk.x.data(), in_pad_, n, wk.h.data(), l1_.out_padded(), threads);
  l2_.run_parallel(wk.h.data(), l1_.out_padded(), n, wk.out.data(), l2_.out_padded(), threads);
}

}  // namespace mmism
