#include "heads/vote_module.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {

VotingModule::VotingModule(const WeightsFile& w, const std::string& p, int c, int num_seeds)
    : c_(c), n_(num_seeds) {
  l1_ = load_point_linear(w, p + ".conv1", Bias::Yes, p + ".bn1", c, c, true);
  l2_ = load_point_linear(w, p + ".conv2", Bias::Yes, p + ".bn2", c, c, true);
  l3_ = load_point_linear(w, p + ".conv3", Bias::Yes, "", c, 3 + c, false);
}

void VotingModule::plan(Work& wk) const {
  const int n = n_;
  wk.h1.resize({n, l1_.out_padded()});
  wk.h2.resize({n, l2_.out_padded()});
  wk.net.resize({n, l3_.out_padded()});
  wk.xyz.resize({n, 3});
  wk.feat.resize({n, c_});
  for (Tensor* t : {&wk.h1, &wk.h2, &wk.net, &wk.xyz, &wk.feat}) t->fill(0.f);
}

void VotingModule::run_rows(const float* seed_xyz, const float* seed_feat, int64_t ld, Work& wk, int r0,
                            int r1, double* ms) const {
  if (r1 <= r0) return;
  const auto t0 = std::chrono::steady_clock::now();
  const int n = r1 - r0;
  const int64_t ld1 = l1_.out_padded(), ld2 = l2_.out_padded(), ld3 = l3_.out_padded();
  float* h1 = wk.h1.data() + r0 * ld1;
  float* h2 = wk.h2.data() + r0 * ld2;
  float* net = wk.net.data() + r0 * ld3;
  l1_.run(seed_feat + r0 * ld, ld, n, h1, ld1);
  l2_.run(h1, ld1, n, h2, ld2);
  l3_.run(h2, ld2, n, net, ld3);
  for (int i = r0; i < r1; ++i) {
    const float* r = wk.net.data() + i * ld3;
    for (int k = 0; k < 3; ++k) wk.xyz[i * 3 + k] = seed_xyz[i * 3 + k] + r[k];
    const float* s = seed_feat + i * ld;
    float* f = wk.feat.data() + int64_t(i) * c_;
    for (int c = 0; c < c_; ++c) f[c] = s[c] + r[3 + c];
  }
  // The squared norms of kGroup rows side by side: each row's sum runs over its channels in
  // order as before, but the rows' dependency chains of adds now overlap instead of one
  // row's ~256 adds waiting on each other.
  constexpr int kGroup = 8;
  for (int i0 = r0; i0 < r1; i0 += kGroup) {
    const int g = std::min(kGroup, r1 - i0);
    float* f[kGroup];
    float ss[kGroup];
    for (int q = 0; q < kGroup; ++q) {
      f[q] = wk.feat.data() + int64_t(i0 + std::min(q, g - 1)) * c_;  // a short group repeats its last row
      ss[q] = 0.f;
    }
    for (int c = 0; c < c_; ++c)
      for (int q = 0; q < kGroup; ++q) ss[q] += f[q][c] * f[q][c];
    for (int q = 0; q < g; ++q) {
      const float norm = std::sqrt(ss[q]);  // no epsilon, as VoteNet
      for (int c = 0; c < c_; ++c) f[q][c] = f[q][c] / norm;
    }
  }
  if (ms) ms[0] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void VotingModule::run(const float* seed_xyz, const float* seed_feat, int64_t ld, Work& wk,
                       int threads) const {
  const int n = n_;
  const int nt = std::max(1, std::min(threads, n / 64));
  kern::parallel(nt, [&](int i, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n / 8 + team - 1) / team * 8;
    run_rows(seed_xyz, seed_feat, ld, wk, std::min(n, i * per), std::min(n, (i + 1) * per), nullptr);
  });
}

}  // namespace mmism
