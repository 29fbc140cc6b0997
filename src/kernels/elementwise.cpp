// Channel-wise and element-wise kernels. Per-pixel reductions over channels walk the planes in
// blocks of pixels with a small stack buffer so every inner loop is contiguous.
#include "src/kernels/elementwise.h"

#include "src/kernels/act_packet.h"
#include "src/runtime/parallel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace mmism {
namespace {

constexpr int kBlock = 256;  // pixels per block of the channel reductions
constexpr int64_t kParMin = kern::kParallelMinElems;

void check_same(ConstCHW a, ConstCHW b, const char* what) {
  if (a.c != b.c || a.h != b.h || a.w != b.w)
    throw std::invalid_argument(std::string(what) + ": shape mismatch " + std::to_string(a.c) +
                                "x" + std::to_string(a.h) + "x" + std::to_string(a.w) + " vs " +
                                std::to_string(b.c) + "x" + std::to_string(b.h) + "x" +
                                std::to_string(b.w));
}

// Calls f(p0, n) for each block of n <= kBlock pixels [p0, p0 + n) of in's planes: the frame of
// the per-pixel reductions over channels.
template <class F>
void for_each_pixel_block(ConstCHW in, int threads, F&& f) {
  const int64_t P = in.plane();
  const int64_t blocks = (P + kBlock - 1) / kBlock;
  kern::parallel_for(in.numel() >= kParMin ? threads : 1, blocks, [&](int64_t b) {
    const int64_t p0 = b * kBlock;
    f(p0, int(std::min<int64_t>(kBlock, P - p0)));
  });
}

// y[i] = exp(x[i] - mx[i]) and sum[i] += y[i] for i < n, on packets (Eigen's exp: a libm call
// per value cost as much as the rest of the segmentation head), the tail through a padded packet.
// y may alias x.
void exp_shifted_accumulate(const float* x, const float* mx, float* y, float* sum, int n) {
  using namespace Eigen::internal;
  using kern::Packet;
  constexpr int P = kern::kPacket;
  int i = 0;
  for (; i + P <= n; i += P) {
    const Packet e = pexp(psub(ploadu<Packet>(x + i), ploadu<Packet>(mx + i)));
    pstoreu(y + i, e);
    pstoreu(sum + i, padd(ploadu<Packet>(sum + i), e));
  }
  if (i < n) {
    alignas(64) float a[P] = {}, m[P] = {};
    std::memcpy(a, x + i, sizeof(float) * size_t(n - i));
    std::memcpy(m, mx + i, sizeof(float) * size_t(n - i));
    pstore(a, pexp(psub(pload<Packet>(a), pload<Packet>(m))));
    for (int k = 0; k < n - i; ++k) {
      y[i + k] = a[k];
      sum[i + k] += a[k];
    }
  }
}

}  // namespace

void batchnorm(const BatchNormParams& bn, ConstCHW in, CHW out, int threads) {
  check_same(in, out, "batchnorm");
  const size_t C = size_t(in.c);
  if (bn.gamma.size() != C || bn.beta.size() != C || bn.mean.size() != C || bn.var.size() != C)
    throw std::invalid_argument("batchnorm: parameters must have " + std::to_string(in.c) +
                                " channels");
  const int64_t P = in.plane();
  kern::parallel_for(in.numel() >= kParMin ? threads : 1, in.c, [&](int64_t c) {
    // y = x * scale + shift, scale = gamma / sqrt(var + eps), shift = beta - mean * scale
    const float scale = bn.gamma[c] / std::sqrt(bn.var[c] + bn.eps);
    const float shift = bn.beta[c] - bn.mean[c] * scale;
    const float* x = in.channel(c);
    float* y = out.channel(c);
    for (int64_t i = 0; i < P; ++i) y[i] = x[i] * scale + shift;
  });
}

void add(ConstCHW a, ConstCHW b, CHW out, int threads) {
  check_same(a, b, "add");
  check_same(a, out, "add");
  const int64_t n = a.numel();
  const float* x = a.data;
  const float* y = b.data;
  float* z = out.data;
  // Contiguous ranges, one inner loop each (vectorised).
  const int nt = n >= kParMin ? kern::team(threads) : 1;
  kern::parallel(nt, [&](int t, int k) {
    const int64_t i1 = n * (t + 1) / k;
    for (int64_t i = n * t / k; i < i1; ++i) z[i] = x[i] + y[i];
  });
}

void concat_channels(const std::vector<ConstCHW>& parts, CHW out) {
  int c = 0;
  for (const ConstCHW& p : parts) {
    if (p.h != out.h || p.w != out.w)
      throw std::invalid_argument("concat_channels: part is " + std::to_string(p.h) + "x" +
                                  std::to_string(p.w) + ", output " + std::to_string(out.h) + "x" +
                                  std::to_string(out.w));
    c += p.c;
  }
  if (c != out.c)
    throw std::invalid_argument("concat_channels: parts have " + std::to_string(c) +
                                " channels, output " + std::to_string(out.c));
  float* dst = out.data;
  for (const ConstCHW& p : parts) {
    const size_t n = size_t(p.numel());
    if (dst != p.data) std::memmove(dst, p.data, n * sizeof(float));
    dst += n;
  }
}

void softmax_channels(ConstCHW in, CHW out, int threads) {
  check_same(in, out, "softmax_channels");
  const int C = in.c;
  for_each_pixel_block(in, threads, [&](int64_t p0, int n) {
    float mx[kBlock], sum[kBlock];
    std::fill(mx, mx + n, -INFINITY);
    std::fill(sum, sum + n, 0.f);
    for (int c = 0; c < C; ++c) {
      const float* x = in.channel(c) + p0;
      for (int i = 0; i < n; ++i) mx[i] = std::max(mx[i], x[i]);
    }
    for (int c = 0; c < C; ++c) exp_shifted_accumulate(in.channel(c) + p0, mx, out.channel(c) + p0, sum, n);
    for (int i = 0; i < n; ++i) sum[i] = 1.f / sum[i];
    for (int c = 0; c < C; ++c) {
      float* y = out.channel(c) + p0;
      for (int i = 0; i < n; ++i) y[i] *= sum[i];
    }
  });
}

void l2_normalize_channels(ConstCHW in, CHW out, int threads) {
  check_same(in, out, "l2_normalize_channels");
  const int C = in.c;
  for_each_pixel_block(in, threads, [&](int64_t p0, int n) {
    float ss[kBlock];
    std::fill(ss, ss + n, 0.f);
    for (int c = 0; c < C; ++c) {
      const float* x = in.channel(c) + p0;
      for (int i = 0; i < n; ++i) ss[i] += x[i] * x[i];
    }
    // F.normalize: x / max(||x||, eps), eps = 1e-12
    for (int i = 0; i < n; ++i) ss[i] = std::max(std::sqrt(ss[i]), 1e-12f);
    for (int c = 0; c < C; ++c) {
      const float* x = in.channel(c) + p0;
      float* y = out.channel(c) + p0;
      for (int i = 0; i < n; ++i) y[i] = x[i] / ss[i];
    }
  });
}

void spatial_mean(ConstCHW in, float* out) {
  const int64_t P = in.plane();
  for (int c = 0; c < in.c; ++c) {
    const float* x = in.channel(c);
    double s = 0;  // double: the mean of a large plane keeps full float precision
    for (int64_t i = 0; i < P; ++i) s += x[i];
    out[c] = P > 0 ? float(s / double(P)) : 0.f;
  }
}

void interleave_add_elu_row(float* orow, const float* q0, const float* q1, int w, bool accumulate) {
  using namespace Eigen::internal;
  using kern::Packet;
  constexpr int kP = kern::kPacket, kHalf = kP / 2;
  // Lanes 2i from q0 (duplicated), lanes 2i + 1 from q1: pselect takes a where the mask is set.
  alignas(64) float bits[kP];
  for (int i = 0; i < kP; ++i) {
    const uint32_t m = i % 2 == 0 ? 0xffffffffu : 0u;
    std::memcpy(&bits[i], &m, sizeof m);
  }
  const Packet even = pload<Packet>(bits), zero = pset1<Packet>(0.f);
  int x = 0;
  for (; x + kHalf <= w; x += kHalf) {
    Packet v = pselect(even, ploaddup<Packet>(q0 + x), ploaddup<Packet>(q1 + x));
    if (accumulate) v = padd(ploadu<Packet>(orow + 2 * x), v);
    // + 0 first, as apply_act's bias_act_span does (it turns -0 into +0).
    pstoreu(orow + 2 * x, kern::act_packet(Act::ELU, padd(v, zero)));
  }
  if (x == w) return;
  for (int i = x; i < w; ++i) {
    orow[2 * i] = accumulate ? orow[2 * i] + q0[i] : q0[i];
    orow[2 * i + 1] = accumulate ? orow[2 * i + 1] + q1[i] : q1[i];
  }
  kern::bias_act_span(Act::ELU, 0.f, orow + 2 * x, 2 * (w - x));
}

}  // namespace mmism
