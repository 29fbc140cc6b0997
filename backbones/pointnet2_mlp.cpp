#include "backbones/pointnet2_mlp.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "kernels/conv2d.h"
#include "weights/load_layers.h"

#ifdef __AVX512F__
// GCC 12 flags the undefined-vector idiom inside its own AVX-512 headers (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#endif

namespace mmism {
namespace {

constexpr int S = PointLinear::kStrip;

#ifdef __AVX512F__
// 8 rows x 32 columns: 16 accumulators, per k two weight loads and eight broadcasts.
// Accumulators start from the bias (init) or, when init is null, from C (a later K chunk).
// kMode 0: store (ReLU if relu); 1: running max into C (ReLU implied by C starting at 0).
template <int kMode>
inline void tile8(const float* A, int64_t lda, int K, const float* W, const float* init, bool relu,
                  float* C, int64_t ldc) {
  __m512 c[8][2];
  if (init) {
    const __m512 b0 = _mm512_loadu_ps(init), b1 = _mm512_loadu_ps(init + 16);
    for (int r = 0; r < 8; ++r) c[r][0] = b0, c[r][1] = b1;
  } else {
    for (int r = 0; r < 8; ++r) c[r][0] = _mm512_loadu_ps(C + r * ldc), c[r][1] = _mm512_loadu_ps(C + r * ldc + 16);
  }
  const float* a[8];
  for (int r = 0; r < 8; ++r) a[r] = A + r * lda;
  for (int k = 0; k < K; ++k) {
    const __m512 w0 = _mm512_load_ps(W + k * S), w1 = _mm512_load_ps(W + k * S + 16);
#pragma GCC unroll 8
    for (int r = 0; r < 8; ++r) {
      const __m512 x = _mm512_set1_ps(a[r][k]);
      c[r][0] = _mm512_fmadd_ps(x, w0, c[r][0]);
      c[r][1] = _mm512_fmadd_ps(x, w1, c[r][1]);
    }
  }
  if (kMode == 0) {
    const __m512 z = _mm512_setzero_ps();
    for (int r = 0; r < 8; ++r) {
      __m512 y0 = c[r][0], y1 = c[r][1];
      if (relu) y0 = _mm512_max_ps(y0, z), y1 = _mm512_max_ps(y1, z);
      _mm512_storeu_ps(C + r * ldc, y0);
      _mm512_storeu_ps(C + r * ldc + 16, y1);
    }
  } else {
    __m512 m0 = _mm512_loadu_ps(C), m1 = _mm512_loadu_ps(C + 16);
    for (int r = 0; r < 8; ++r) m0 = _mm512_max_ps(m0, c[r][0]), m1 = _mm512_max_ps(m1, c[r][1]);
    _mm512_storeu_ps(C, m0);
    _mm512_storeu_ps(C + 16, m1);
  }
}
#endif

// Depth of a K chunk: a 32-column weight strip of it (16 KiB) stays in L1 while every row tile
// of the call goes through it, instead of the whole weight matrix streaming from L2 per tile.
constexpr int kKChunk = 128;

// One row, one strip: the remainder path and the portable build.
inline void row_strip(const float* a, int K, const float* W, const float* b, float* acc) {
  for (int j = 0; j < S; ++j) acc[j] = b[j];
  for (int k = 0; k < K; ++k) {
    const float x = a[k];
    const float* w = W + k * S;
    for (int j = 0; j < S; ++j) acc[j] += x * w[j];
  }
}

}  // namespace

PointLinear::PointLinear(int in, int out, const std::vector<float>& weight,
                         const std::vector<float>& bias, bool relu)
    : in_(in), out_(out), out_pad_((out + S - 1) / S * S), relu_(relu) {
  if (in < 0 || out <= 0 || weight.size() != size_t(in) * out || (!bias.empty() && bias.size() != size_t(out)))
    throw std::invalid_argument("PointLinear: inconsistent sizes (in " + std::to_string(in) + ", out " +
                                std::to_string(out) + ", weight " + std::to_string(weight.size()) + ")");
  packed_.resize({int64_t(out_pad_ / S), int64_t(std::max(in, 1)), int64_t(S)});
  packed_.fill(0.f);
  for (int o = 0; o < out; ++o)
    for (int k = 0; k < in; ++k)
      packed_[(int64_t(o / S) * in + k) * S + o % S] = weight[size_t(o) * in + k];
  bias_.assign(out_pad_ + S, 0.f);
  for (int o = 0; o < out && !bias.empty(); ++o) bias_[o] = bias[o];
}

void PointLinear::run(const float* X, int64_t ldx, int rows, float* Y, int64_t ldy) const {
  const int strips = out_pad_ / S;
  const float* P = packed_.data();
  const int tiled = rows / 8 * 8;
#ifdef __AVX512F__
  if (small_weights()) {  // all of W fits L1 next to an A tile: tile outer
    for (int r0 = 0; r0 < tiled; r0 += 8)
      for (int s = 0; s < strips; ++s)
        tile8<0>(X + r0 * ldx, ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, relu_,
                 Y + r0 * ldy + s * S, ldy);
  } else {
  // Strip outer, K chunk, then row tiles; later chunks continue from the partial sums in Y
  // (the same sequence of FMAs as one pass, so the result does not depend on the chunking).
  for (int s = 0; s < strips; ++s)
    for (int k0 = 0; k0 < in_; k0 += kKChunk) {
      const int kl = std::min(kKChunk, in_ - k0);
      const bool last = k0 + kl >= in_;
      const float* W = P + (int64_t(s) * in_ + k0) * S;
      for (int r0 = 0; r0 < tiled; r0 += 8)
        tile8<0>(X + r0 * ldx + k0, ldx, kl, W, k0 == 0 ? bias_.data() + s * S : nullptr, last && relu_,
                 Y + r0 * ldy + s * S, ldy);
    }
  }
  int r0 = tiled;
#else
  int r0 = 0;
  (void)tiled;
#endif
  float acc[S];
  for (; r0 < rows; ++r0)
    for (int s = 0; s < strips; ++s) {
      row_strip(X + r0 * ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, acc);
      float* y = Y + r0 * ldy + s * S;
      for (int j = 0; j < S; ++j) y[j] = relu_ ? std::max(acc[j], 0.f) : acc[j];
    }
}

void PointLinear::run_parallel(const float* X, int64_t ldx, int rows, float* Y, int64_t ldy,
                               int threads) const {
  const int tiles = (rows + 7) / 8;
  if (threads <= 1 || flops(rows) < 4e6 || tiles < 2) {
    run(X, ldx, rows, Y, ldy);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int t = 0; t < threads; ++t) {
    const int per = (tiles + threads - 1) / threads;
    const int b = std::min(rows, t * per * 8), e = std::min(rows, (t + 1) * per * 8);
    if (b < e) run(X + b * ldx, ldx, e - b, Y + b * ldy, ldy);
  }
}

void PointLinear::run_maxpool(const float* X, int64_t ldx, int rows, int group, float* pooled,
                              int64_t ldp) const {
  if (!relu_ || group <= 0 || group % kRows != 0 || rows % group != 0)
    throw std::invalid_argument("PointLinear::run_maxpool: needs a ReLU layer and whole groups of 8k rows");
  const int strips = out_pad_ / S;
  const float* P = packed_.data();
  for (int g = 0; g < rows / group; ++g) std::memset(pooled + g * ldp, 0, sizeof(float) * out_pad_);
#ifdef __AVX512F__
  for (int r0 = 0; r0 < rows; r0 += 8) {
    float* dst = pooled + (r0 / group) * ldp;
    for (int s = 0; s < strips; ++s)
      tile8<1>(X + r0 * ldx, ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, true,
               dst + s * S, 0);
  }
#else
  float acc[S];
  for (int r0 = 0; r0 < rows; ++r0) {
    float* dst = pooled + (r0 / group) * ldp;
    for (int s = 0; s < strips; ++s) {
      row_strip(X + r0 * ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, acc);
      for (int j = 0; j < S; ++j) dst[s * S + j] = std::max(dst[s * S + j], acc[j]);
    }
  }
#endif
}

void PointLinear::run_maxpool_tiles(const float* X, int64_t ldx, int tiles, const int32_t* owner,
                                    float* pooled, int64_t ldp) const {
  if (!relu_) throw std::invalid_argument("PointLinear::run_maxpool_tiles: needs a ReLU layer");
  const int strips = out_pad_ / S;
  const float* P = packed_.data();
#ifdef __AVX512F__
  if (!small_weights() && in_ <= kKChunk) {  // strip outer: the strip stays in L1 for all tiles
    for (int s = 0; s < strips; ++s)
      for (int t = 0; t < tiles; ++t)
        tile8<1>(X + int64_t(t) * 8 * ldx, ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, true,
                 pooled + owner[t] * ldp + s * S, 0);
    return;
  }
#endif
  for (int t = 0; t < tiles; ++t) {
    float* dst = pooled + owner[t] * ldp;
    const float* A = X + int64_t(t) * 8 * ldx;
#ifdef __AVX512F__
    for (int s = 0; s < strips; ++s)
      tile8<1>(A, ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, true, dst + s * S, 0);
#else
    float acc[S];
    for (int r = 0; r < 8; ++r)
      for (int s = 0; s < strips; ++s) {
        row_strip(A + r * ldx, in_, P + int64_t(s) * in_ * S, bias_.data() + s * S, acc);
        for (int j = 0; j < S; ++j) dst[s * S + j] = std::max(dst[s * S + j], acc[j]);
      }
#endif
  }
}

void load_folded_conv1x1(const WeightsFile& w, const std::string& conv_prefix,
                         const std::string& bn_prefix, int in, int out, std::vector<float>& weight,
                         std::vector<float>& bias) {
  const std::string wn = conv_prefix + ".weight";
  const TensorEntry& e = w.entry(wn);
  const Shape& s = e.shape;
  bool ok = s.size() >= 2 && s.size() <= 4 && s[0] == out && s[1] == in;
  for (size_t i = 2; ok && i < s.size(); ++i) ok = s[i] == 1;
  if (!ok)
    throw WeightsError(w.source() + ": tensor " + wn + " has shape " + shape_str(s) + ", expected [" +
                       std::to_string(out) + ", " + std::to_string(in) + "(, 1, 1)]");
  weight = w.floats(wn);
  bias.clear();
  if (w.has(conv_prefix + ".bias")) bias = w.floats(conv_prefix + ".bias", Shape{int64_t(out)});
  if (!bn_prefix.empty()) {
    const BatchNormParams bn = load_batchnorm(w, bn_prefix, out, 1e-5f);
    fold_batchnorm(bn, weight, bias, out);
  }
}

PointLinear load_point_linear(const WeightsFile& w, const std::string& conv_prefix,
                              const std::string& bn_prefix, int in, int out, bool relu) {
  std::vector<float> wt, b;
  load_folded_conv1x1(w, conv_prefix, bn_prefix, in, out, wt, b);
  return PointLinear(in, out, wt, b, relu);
}

}  // namespace mmism
