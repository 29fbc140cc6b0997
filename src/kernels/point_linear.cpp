#include "src/kernels/point_linear.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "src/kernels/conv2d.h"
#include "src/kernels/point_common.h"

namespace mmism {
namespace {

constexpr int S = PointLinear::kStrip;

using pointops::Packet;
constexpr int V = pointops::kPacket;  // floats per packet; a strip holds S / V of them
constexpr int kPerStrip = S / V;
// Packets of columns per tile: 8 x kMaxNV accumulators, kMaxNV weights and one broadcast fit
// the 32 vector registers of AVX-512 and NEON with kMaxNV = 3; AVX2 and SSE have 16.
constexpr int kMaxNV = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS >= 32 ? 3 : 1;

// 8 rows x NV packets of columns. Wider than one 32-column strip, a tile takes its columns
// from consecutive strips: W[v] is the k = 0 row of its packet, next rows S floats apart. Each
// output is still the bias followed by one pmadd per k in order (fused where the ISA has FMA),
// so the tile shape does not change a bit of the result.
// Accumulators start from the bias (init) or, when init is null, from C (a later K chunk).
// kMode 0: store (ReLU if relu); 1: running max into C (ReLU implied by C starting at 0).
template <int kMode, int NV, bool kList>
inline void tile8(const float* A, int64_t lda, int K, const uint16_t* ks, int kbase, const float* const* W,
                  const float* init, bool relu, float* C, int64_t ldc) {
  using namespace Eigen::internal;
  Packet c[8][NV];
  if (init) {
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) {
      const Packet b = ploadu<Packet>(init + v * V);
      for (int r = 0; r < 8; ++r) c[r][v] = b;
    }
  } else {
    for (int r = 0; r < 8; ++r)
#pragma GCC unroll 3
      for (int v = 0; v < NV; ++v) c[r][v] = ploadu<Packet>(C + r * ldc + v * V);
  }
  const float* a[8];
  for (int r = 0; r < 8; ++r) a[r] = A + r * lda;
  const float* w[NV];
  for (int v = 0; v < NV; ++v) w[v] = W[v];
  for (int i = 0; i < K; ++i) {
    const int k = kList ? int(ks[i]) - kbase : i;
    Packet wv[NV];
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) wv[v] = pload<Packet>(w[v] + k * S);
#pragma GCC unroll 8
    for (int r = 0; r < 8; ++r) {
      const Packet x = pset1<Packet>(a[r][k]);
#pragma GCC unroll 3
      for (int v = 0; v < NV; ++v) c[r][v] = pmadd(x, wv[v], c[r][v]);
    }
  }
  if (kMode == 0) {
    const Packet z = pset1<Packet>(0.f);
    for (int r = 0; r < 8; ++r)
#pragma GCC unroll 3
      for (int v = 0; v < NV; ++v) pstoreu(C + r * ldc + v * V, relu ? pmax(z, c[r][v]) : c[r][v]);
  } else {
#pragma GCC unroll 3
    for (int v = 0; v < NV; ++v) {
      Packet m = ploadu<Packet>(C + v * V);
      for (int r = 0; r < 8; ++r) m = pmax(c[r][v], m);
      pstoreu(C + v * V, m);
    }
  }
}

// Column groups of a layer: the packets that hold its out columns (not the strip padding past
// them: the voting module's 259 columns are 17 packets on AVX-512, not 18) split into as few
// groups of <= kMaxNV as possible, as even as possible (4 packets -> 2 + 2, 8 -> 3 + 3 + 2).
struct ColGroups {
  int n = 0, nvec = 0;
  explicit ColGroups(int packets) : n((packets + kMaxNV - 1) / kMaxNV), nvec(packets) {}
  static ColGroups of_layer(int out) { return ColGroups((out + V - 1) / V); }
  int computed() const { return nvec * V; }  // columns the tiles write
  int size(int g) const { return nvec / n + (g < nvec % n ? 1 : 0); }
  int first(int g) const { return g * (nvec / n) + std::min(g, nvec % n); }
};

// The columns k0 + k (k < K) of an 8-row tile at A where some row is not zero, ascending, into
// ks (room for K + 16); returns how many. A -0 counts as zero. A tile's FMAs with a column of
// zeros add +-0 to each accumulator, which leaves it as it was (finite weights, an accumulator
// that is not -0), so skipping them keeps every bit (PointLinear::set_skip_zero_columns). In the
// set abstractions' layers 2-3 about 30 % of a tile's columns are zero.
inline int live_columns(const float* A, int64_t lda, int K, int k0, uint16_t* ks) {
  int n = 0;
#ifdef __AVX512F__
  // 16 columns at a time: OR the 8 rows' bits, test all but the sign bit, and compress the
  // live columns' indices into the list (it has 16 entries of slack for the full store).
  const __m512i magnitude = _mm512_set1_epi32(0x7fffffff);
  const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  for (int c0 = 0; c0 < K; c0 += 16) {
    const __mmask16 in = K - c0 >= 16 ? __mmask16(0xffff) : __mmask16((1u << (K - c0)) - 1);
    __m512i acc = _mm512_setzero_si512();
    for (int r = 0; r < 8; ++r) acc = _mm512_or_si512(acc, _mm512_maskz_loadu_epi32(in, A + r * lda + c0));
    const __mmask16 live = _mm512_test_epi32_mask(acc, magnitude);
    const __m512i idx = _mm512_maskz_compress_epi32(live, _mm512_add_epi32(iota, _mm512_set1_epi32(k0 + c0)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(ks + n), _mm512_cvtepi32_epi16(idx));
    n += __builtin_popcount(unsigned(live));
  }
#else
  for (int c0 = 0; c0 < K; c0 += 64) {
    const int cn = std::min(64, K - c0);
    uint32_t u[64] = {};
    for (int r = 0; r < 8; ++r) {
      const float* a = A + r * lda + c0;
      for (int k = 0; k < cn; ++k) {
        uint32_t bits;
        std::memcpy(&bits, a + k, 4);
        u[k] |= bits << 1;
      }
    }
    for (int k = 0; k < cn; ++k) {
      ks[n] = uint16_t(k0 + c0 + k);
      n += u[k] != 0;
    }
  }
#endif
  return n;
}

// tile8 at a group's packet count (size <= kMaxNV).
template <int kMode, bool kList>
inline void tile8_sized(int size, const float* A, int64_t lda, int K, const uint16_t* ks, int kbase,
                        const float* const* W, const float* init, bool relu, float* C, int64_t ldc) {
  if (kMaxNV >= 3 && size == 3)
    tile8<kMode, 3, kList>(A, lda, K, ks, kbase, W, init, relu, C, ldc);
  else if (kMaxNV >= 2 && size == 2)
    tile8<kMode, 2, kList>(A, lda, K, ks, kbase, W, init, relu, C, ldc);
  else
    tile8<kMode, 1, kList>(A, lda, K, ks, kbase, W, init, relu, C, ldc);
}

// One 8-row tile over column group g of K rows k0.. of packed P (with ks: only its nk
// columns, absolute k, A and W still starting at k0).
template <int kMode>
inline void tile8_group(const float* A, int64_t lda, int K, const float* P, int in, int k0, const ColGroups& cg,
                        int g, const float* bias, bool relu, float* C, int64_t ldc,
                        const uint16_t* ks = nullptr, int nk = 0) {
  const int first = cg.first(g), size = cg.size(g);
  const float* W[kMaxNV];
  for (int v = 0; v < size; ++v) {
    const int q = first + v;
    W[v] = P + (int64_t(q / kPerStrip) * in + k0) * S + (q % kPerStrip) * V;
  }
  const float* init = bias ? bias + first * V : nullptr;
  float* Cg = C + first * V;
  if (ks && nk < K)
    tile8_sized<kMode, true>(size, A, lda, nk, ks, k0, W, init, relu, Cg, ldc);
  else  // no list, or no zero column in it: the dense loop
    tile8_sized<kMode, false>(size, A, lda, K, nullptr, 0, W, init, relu, Cg, ldc);
}

// Depth of a K chunk: a 32-column weight strip of it (16 KiB) stays in L1 while every row tile
// of the call goes through it, instead of the whole weight matrix streaming from L2 per tile.
constexpr int kKChunk = 128;

// One row, one strip: the rows after the last whole 8-row tile; the row's first k1 values at
// a1, the next K - k1 at a2 (one sum over k in order either way).
inline void row_strip(const float* a1, int k1, const float* a2, int K, const float* W, const float* b,
                      float* acc) {
  for (int j = 0; j < S; ++j) acc[j] = b[j];
  for (int k = 0; k < K; ++k) {
    const float x = k < k1 ? a1[k] : a2[k - k1];
    const float* w = W + k * S;
    for (int j = 0; j < S; ++j) acc[j] += x * w[j];
  }
}

// Each thread's live-column lists of the tiles of one call (grown once, then reused): tile t's
// list of K chunk c (columns from k0) at t * stride() + k0, its length at t * chunks + c (the
// stride leaves the 16 entries of slack that live_columns() may write past a list).
struct LiveLists {
  std::vector<uint16_t> ks;
  std::vector<int> n;
  int K = 0, chunks = 1;
  void reserve(int tiles, int k, int nchunks) {
    K = k, chunks = nchunks;
    if (ks.size() < size_t(tiles) * stride()) ks.resize(size_t(tiles) * stride());
    if (n.size() < size_t(tiles) * chunks) n.resize(size_t(tiles) * chunks);
  }
  size_t stride() const { return size_t(K) + 16; }
  const uint16_t* list(int t, int k0) const { return ks.data() + size_t(t) * stride() + k0; }
  int count(int t, int c) const { return n[size_t(t) * chunks + c]; }
  void build(int t, int c, const float* A, int64_t lda, int kl, int k0) {
    n[size_t(t) * chunks + c] = live_columns(A, lda, kl, k0, ks.data() + size_t(t) * stride() + k0);
  }
};
thread_local LiveLists t_live;

// The lists of one call, or none (a layer that does not skip: dense tiles, nothing built).
struct CallLists {
  LiveLists* l;
  void reserve(int tiles, int K, int chunks) {
    if (l) l->reserve(tiles, K, chunks);
  }
  void build(int t, int c, const float* A, int64_t lda, int kl, int k0) {
    if (l) l->build(t, c, A, lda, kl, k0);
  }
  const uint16_t* list(int t, int k0) const { return l ? l->list(t, k0) : nullptr; }
  int count(int t, int c) const { return l ? l->count(t, c) : 0; }
};

}  // namespace

PointLinear::PointLinear(int in, int out, const std::vector<float>& weight,
                         const std::vector<float>& bias, bool relu)
    : in_(in), out_(out), out_pad_(pointops::round_up(out, S)), relu_(relu) {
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

void PointLinear::set_skip_zero_columns(bool on) {
  if (on && in_ > 65536 - 16)  // the lists hold column indices in 16 bits
    throw std::invalid_argument("PointLinear: too many inputs (" + std::to_string(in_) +
                                ") to skip zero columns");
  skip_zero_columns_ = on;
}

void PointLinear::run(const float* X, int64_t ldx, int rows, float* Y, int64_t ldy) const {
  run_parts(X, ldx, in_, nullptr, 0, rows, Y, ldy);
}

void PointLinear::run_concat(const float* X1, int64_t ld1, int k1, const float* X2, int64_t ld2, int rows,
                             float* Y, int64_t ldy) const {
  if (k1 < 0 || k1 > in_ || (k1 < in_ && !X2))
    throw std::invalid_argument("PointLinear::run_concat: first part of " + std::to_string(k1) +
                                " columns does not fit " + std::to_string(in_) + " inputs");
  run_parts(X1, ld1, k1, X2, ld2, rows, Y, ldy);
}

void PointLinear::run_parts(const float* X1, int64_t ld1, int k1, const float* X2, int64_t ld2, int rows,
                            float* Y, int64_t ldy) const {
  const int strips = out_pad_ / S;
  const float* P = packed_.data();
  const int tiled = rows / 8 * 8;
  const ColGroups cg = ColGroups::of_layer(out_);
  CallLists live{skip_zero_columns_ ? &t_live : nullptr};
  if (small_weights() && k1 == in_) {  // all of W fits L1 next to an A tile: tile outer
    live.reserve(1, in_, 1);
    for (int r0 = 0; r0 < tiled; r0 += 8) {
      live.build(0, 0, X1 + r0 * ld1, ld1, in_, 0);
      for (int g = 0; g < cg.n; ++g)
        tile8_group<0>(X1 + r0 * ld1, ld1, in_, P, in_, 0, cg, g, bias_.data(), relu_,
                       Y + r0 * ldy, ldy, live.list(0, 0), live.count(0, 0));
    }
  } else {
  live.reserve(tiled / 8, in_, (in_ + kKChunk - 1) / kKChunk + 1);
  // Column group outer, K chunk, then row tiles; later chunks continue from the partial sums
  // in Y (the same sequence of FMAs as one pass, so the result does not depend on the chunking,
  // nor on a chunk ending early where the row's second part begins).
  for (int g = 0; g < cg.n; ++g)
    for (int k0 = 0, c = 0; k0 < in_; ++c) {
      const bool first_part = k0 < k1;
      const int kl = std::min(kKChunk, (first_part ? k1 : in_) - k0);
      const float* A = first_part ? X1 + k0 : X2 + (k0 - k1);
      const int64_t lda = first_part ? ld1 : ld2;
      const bool last = k0 + kl >= in_;
      for (int r0 = 0; r0 < tiled; r0 += 8) {
        if (g == 0) live.build(r0 / 8, c, A + r0 * lda, lda, kl, k0);  // the group to read it first
        tile8_group<0>(A + r0 * lda, lda, kl, P, in_, k0, cg, g, k0 == 0 ? bias_.data() : nullptr,
                       last && relu_, Y + r0 * ldy, ldy, live.list(r0 / 8, k0), live.count(r0 / 8, c));
      }
      k0 += kl;
    }
  }
  if (cg.computed() < out_pad_)  // the padding packets no tile computes
    for (int r = 0; r < tiled; ++r) std::fill(Y + r * ldy + cg.computed(), Y + r * ldy + out_pad_, 0.f);
  int r0 = tiled;
  float acc[S];
  for (; r0 < rows; ++r0)
    for (int s = 0; s < strips; ++s) {
      row_strip(X1 + r0 * ld1, k1, X2 ? X2 + r0 * ld2 : nullptr, in_, P + int64_t(s) * in_ * S,
                bias_.data() + s * S, acc);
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
  kern::parallel(threads, [&](int t, int nt) {
    const int per = (tiles + nt - 1) / nt;
    const int b = std::min(rows, t * per * 8), e = std::min(rows, (t + 1) * per * 8);
    if (b < e) run(X + b * ldx, ldx, e - b, Y + b * ldy, ldy);
  });
}

void PointLinear::run_maxpool(const float* X, int64_t ldx, int rows, int group, float* pooled,
                              int64_t ldp) const {
  if (!relu_ || group <= 0 || group % kRows != 0 || rows % group != 0)
    throw std::invalid_argument("PointLinear::run_maxpool: needs a ReLU layer and whole groups of 8k rows");
  const float* P = packed_.data();
  for (int g = 0; g < rows / group; ++g) std::memset(pooled + g * ldp, 0, sizeof(float) * out_pad_);
  const ColGroups cg = ColGroups::of_layer(out_);  // the pooled padding columns stay zero
  for (int r0 = 0; r0 < rows; r0 += 8) {
    float* dst = pooled + (r0 / group) * ldp;
    for (int g = 0; g < cg.n; ++g)
      tile8_group<1>(X + r0 * ldx, ldx, in_, P, in_, 0, cg, g, bias_.data(), true, dst, 0);
  }
}

void PointLinear::run_maxpool_tiles(const float* X, int64_t ldx, int tiles, const int32_t* owner,
                                    float* pooled, int64_t ldp) const {
  if (!relu_) throw std::invalid_argument("PointLinear::run_maxpool_tiles: needs a ReLU layer");
  const float* P = packed_.data();
  const ColGroups cg = ColGroups::of_layer(out_);  // the pooled padding columns stay zero
  CallLists live{skip_zero_columns_ ? &t_live : nullptr};
  if (!small_weights() && in_ <= kKChunk) {  // group outer: its weights stay in L1 for all tiles
    live.reserve(tiles, in_, 1);
    for (int g = 0; g < cg.n; ++g)
      for (int t = 0; t < tiles; ++t) {
        const float* A = X + int64_t(t) * 8 * ldx;
        if (g == 0) live.build(t, 0, A, ldx, in_, 0);
        tile8_group<1>(A, ldx, in_, P, in_, 0, cg, g, bias_.data(), true, pooled + owner[t] * ldp, 0,
                       live.list(t, 0), live.count(t, 0));
      }
    return;
  }
  live.reserve(1, in_, 1);
  for (int t = 0; t < tiles; ++t) {
    float* dst = pooled + owner[t] * ldp;
    const float* A = X + int64_t(t) * 8 * ldx;
    live.build(0, 0, A, ldx, in_, 0);
    for (int g = 0; g < cg.n; ++g)
      tile8_group<1>(A, ldx, in_, P, in_, 0, cg, g, bias_.data(), true, dst, 0, live.list(0, 0),
                     live.count(0, 0));
  }
}

}  // namespace mmism
