#include "heads/vote_module.h"

#include <cmath>

#include "runtime/stage_timer.h"

namespace mmism {

VotingModule::VotingModule(const WeightsFile& w, const std::string& p, int c) : c_(c) {
  l1_ = load_point_linear(w, p + ".conv1", p + ".bn1", c, c, true);
  l2_ = load_point_linear(w, p + ".conv2", p + ".bn2", c, c, true);
  l3_ = load_point_linear(w, p + ".conv3", "", c, 3 + c, false);
}

void VotingModule::plan(VoteWork& wk, int n) const {
  wk.h1.resize({n, l1_.out_padded()});
  wk.h2.resize({n, l2_.out_padded()});
  wk.net.resize({n, l3_.out_padded()});
  wk.xyz.resize({n, 3});
  wk.feat.resize({n, c_});
  for (Tensor* t : {&wk.h1, &wk.h2, &wk.net, &wk.xyz, &wk.feat}) t->fill(0.f);
}

void VotingModule::run(const float* seed_xyz, int n, const float* seed_feat, int64_t ld,
                       VoteWork& wk, int threads, std::vector<StageTime>* timings) const {
  StageTimer timer(timings);
  auto t = timer.scope("vgen", (l1_.flops(n) + l2_.flops(n) + l3_.flops(n)) * 1e-9);
  const int64_t ld1 = l1_.out_padded(), ld2 = l2_.out_padded(), ld3 = l3_.out_padded();
  l1_.run_parallel(seed_feat, ld, n, wk.h1.data(), ld1, threads);
  l2_.run_parallel(wk.h1.data(), ld1, n, wk.h2.data(), ld2, threads);
  l3_.run_parallel(wk.h2.data(), ld2, n, wk.net.data(), ld3, threads);
  for (int i = 0; i < n; ++i) {
    const float* r = wk.net.data() + i * ld3;
    for (int k = 0; k < 3; ++k) wk.xyz[i * 3 + k] = seed_xyz[i * 3 + k] + r[k];
    const float* s = seed_feat + i * ld;
    float* f = wk.feat.data() + int64_t(i) * c_;
    float ss = 0.f;
    for (int c = 0; c < c_; ++c) {
      f[c] = s[c] + r[3 + c];
      ss += f[c] * f[c];
    }
    const float norm = std::sqrt(ss);
    for (int c = 0; c < c_; ++c) f[c] = f[c] / norm;
  }
}

}  // namespace mmism
