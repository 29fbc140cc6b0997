#include "backbones/pointnet2_mlp_amx.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#if defined(__x86_64__) && defined(__linux__) && defined(__AVX512F__) && defined(__GNUC__)
#define MMISM_AMX_BUILD 1
// GCC 12 flags the undefined-vector idiom inside its own AVX-512 headers (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <cpuid.h>
#include <immintrin.h>
#include <sys/syscall.h>
#include <unistd.h>
// The AMX functions are compiled for AMX whatever -march says and only called after the run-time
// check.
#define MMISM_AMX_TARGET __attribute__((target("amx-tile,amx-bf16,avx512f,avx512bw,avx512bf16")))
#endif

namespace mmism {
namespace {

uint16_t to_bf16(float f) {  // round to nearest even (finite inputs)
  uint32_t u;
  std::memcpy(&u, &f, 4);
  u += 0x7FFFu + ((u >> 16) & 1u);
  return uint16_t(u >> 16);
}
float from_bf16(uint16_t b) {
  const uint32_t u = uint32_t(b) << 16;
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
void split3(float x, uint16_t& h, uint16_t& m, uint16_t& l) {
  h = to_bf16(x);
  const float r1 = x - from_bf16(h);
  m = to_bf16(r1);
  const float r2 = r1 - from_bf16(m);
  l = to_bf16(r2);
}

#ifdef MMISM_AMX_BUILD
struct alignas(64) TileConfig {
  uint8_t palette = 1, start_row = 0;
  uint8_t reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};

MMISM_AMX_TARGET void configure_tiles() {
  TileConfig c;
  for (int t = 0; t < 8; ++t) c.rows[t] = 16, c.colsb[t] = 64;
  _tile_loadconfig(&c);
}

// 32 floats (two vectors) -> their three BF16 parts, 32 values each.
MMISM_AMX_TARGET inline void split32(__m512 v0, __m512 v1, uint16_t* h, uint16_t* m, uint16_t* l) {
  auto to_f32 = [](__m512i b, __m512& lo, __m512& hi) {
    lo = _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_castsi512_si256(b)), 16));
    hi = _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(_mm512_extracti64x4_epi64(b, 1)), 16));
  };
  const __m512i bh = (__m512i)_mm512_cvtne2ps_pbh(v1, v0);
  __m512 f0, f1;
  to_f32(bh, f0, f1);
  v0 = _mm512_sub_ps(v0, f0);
  v1 = _mm512_sub_ps(v1, f1);
  const __m512i bm = (__m512i)_mm512_cvtne2ps_pbh(v1, v0);
  to_f32(bm, f0, f1);
  v0 = _mm512_sub_ps(v0, f0);
  v1 = _mm512_sub_ps(v1, f1);
  const __m512i bl = (__m512i)_mm512_cvtne2ps_pbh(v1, v0);
  _mm512_storeu_si512(h, bh);
  _mm512_storeu_si512(m, bm);
  _mm512_storeu_si512(l, bl);
}
MMISM_AMX_TARGET void split_row_vec(const float* x, int n32, uint16_t* h, uint16_t* m, uint16_t* l) {
  for (int k = 0; k < n32 * 32; k += 32) split32(_mm512_loadu_ps(x + k), _mm512_loadu_ps(x + k + 16), h + k, m + k, l + k);
}

bool has_avx512_bf16() {
  static const bool ok = [] {
    unsigned a, b, c, d;
    return __get_cpuid_count(7, 1, &a, &b, &c, &d) && (a & (1u << 5));
  }();
  return ok;
}
#endif

}  // namespace

bool amx_available() {
#ifdef MMISM_AMX_BUILD
  static const bool ok = [] {
    if (std::getenv("MMISM_NO_AMX")) return false;
    unsigned a, b, c, d;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    const bool amx_bf16 = d & (1u << 22), amx_tile = d & (1u << 24);
    if (!__get_cpuid_count(7, 1, &a, &b, &c, &d)) return false;
    const bool avx512_bf16 = a & (1u << 5);
    if (!(amx_bf16 && amx_tile && avx512_bf16)) return false;
    // Linux hands out the 8 KiB tile state only on request (ARCH_REQ_XCOMP_PERM, XTILEDATA).
    if (syscall(SYS_arch_prctl, 0x1023, 18) != 0) return false;
    // Self-check on a small product: a broken or emulated unit falls back to FP32.
    const int K = 64, N = 32;
    std::vector<float> w(size_t(N) * K), x(size_t(32) * K), y(size_t(32) * N), bias(N, 0.f);
    for (size_t i = 0; i < w.size(); ++i) w[i] = std::sin(0.37f * float(i)) * 0.9f;
    for (size_t i = 0; i < x.size(); ++i) x[i] = std::cos(0.11f * float(i)) * 1.3f;
    AmxLinear L(K, N, N, w, bias.data(), false);
    std::vector<uint16_t> planes(size_t(3) * 32 * K);
    BF16Split s{planes.data(), planes.data() + 32 * K, planes.data() + 64 * K, K};
    split_bf16(x.data(), K, 32, K, K, s);
    AmxOut o;
    o.y = y.data();
    o.ldy = N;
    L.run(s, 32, o);
    for (int r = 0; r < 32; ++r)
      for (int n = 0; n < N; ++n) {
        double ref = 0;
        for (int k = 0; k < K; ++k) ref += double(x[r * K + k]) * w[n * K + k];
        if (!(std::abs(ref - y[r * N + n]) <= 1e-5 * (1 + std::abs(ref)))) return false;
      }
    return true;
  }();
  return ok;
#else
  return false;
#endif
}

void split_bf16(const float* x, int64_t ldx, int rows, int K, int Kp, BF16Split out) {
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + r * ldx;
    uint16_t *h = out.h + r * out.ld, *m = out.m + r * out.ld, *l = out.l + r * out.ld;
    int k = 0;
#ifdef MMISM_AMX_BUILD
    if (has_avx512_bf16()) {
      split_row_vec(xr, K / 32, h, m, l);
      k = K / 32 * 32;
    }
#endif
    for (; k < K; ++k) split3(xr[k], h[k], m[k], l[k]);
    for (; k < Kp; ++k) h[k] = m[k] = l[k] = 0;
  }
}

AmxLinear::AmxLinear(int in, int out, int out_pad, const std::vector<float>& weight, const float* bias,
                     bool relu)
    : in_(in), out_(out), out_pad_(out_pad), kp_((in + 31) / 32 * 32), relu_(relu) {
  if (out_pad % 32 != 0 || out_pad < out || weight.size() != size_t(in) * out)
    throw std::invalid_argument("AmxLinear: inconsistent sizes");
  const int n16 = out_pad / 16, k32 = kp_ / 32;
  const size_t part = size_t(n16) * k32 * 512;
  packed_.assign(3 * part, 0);
  uint16_t* P = packed_.data();
  for (int n = 0; n < out; ++n)
    for (int k = 0; k < in; ++k) {
      uint16_t h, m, l;
      split3(weight[size_t(n) * in + k], h, m, l);
      const size_t at = (size_t(n / 16) * k32 + k / 32) * 512 + ((k % 32) / 2) * 32 + (n % 16) * 2 + (k % 2);
      P[at] = h;
      P[part + at] = m;
      P[2 * part + at] = l;
    }
  bias_.assign(bias, bias + out_pad);
}

#ifdef MMISM_AMX_BUILD
MMISM_AMX_TARGET void AmxLinear::run(const BF16Split& X, int rows, const AmxOut& o) const {
  configure_tiles();
  const int n16 = out_pad_ / 16, k32 = kp_ / 32;
  const size_t part = size_t(n16) * k32 * 512;
  const uint16_t* P = packed_.data();
  const int64_t sa = X.ld * 2;  // bytes per row of a plane
  alignas(64) float buf[32 * 32];
  const __m512 zero = _mm512_setzero_ps();
  for (int r0 = 0; r0 + 32 <= rows; r0 += 32) {
    const uint16_t* A[3] = {X.h + r0 * X.ld, X.m + r0 * X.ld, X.l + r0 * X.ld};
    for (int nb = 0; nb < n16; nb += 2) {
      _tile_zero(0);
      _tile_zero(1);
      _tile_zero(2);
      _tile_zero(3);
      for (int kc = 0; kc < k32; ++kc) {
        const size_t b0 = (size_t(nb) * k32 + kc) * 512, b1 = (size_t(nb + 1) * k32 + kc) * 512;
        // hh, hm, hl | mh, mm | lh: the products above 2^-24 relative.
        for (int pa = 0; pa < 3; ++pa) {
          _tile_loadd(4, A[pa] + kc * 32, sa);
          _tile_loadd(5, A[pa] + 16 * X.ld + kc * 32, sa);
          for (int pb = 0; pb < 3 - pa; ++pb) {
            _tile_loadd(6, P + pb * part + b0, 64);
            _tile_loadd(7, P + pb * part + b1, 64);
            _tile_dpbf16ps(0, 4, 6);
            _tile_dpbf16ps(1, 4, 7);
            _tile_dpbf16ps(2, 5, 6);
            _tile_dpbf16ps(3, 5, 7);
          }
        }
      }
      _tile_stored(0, buf, 128);
      _tile_stored(1, buf + 16, 128);
      _tile_stored(2, buf + 16 * 32, 128);
      _tile_stored(3, buf + 16 * 32 + 16, 128);
      const int n0 = nb * 16;
      const __m512 bias0 = _mm512_loadu_ps(bias_.data() + n0), bias1 = _mm512_loadu_ps(bias_.data() + n0 + 16);
      if (o.kind == AmxOut::Pool) {
        for (int g = 0; g < 4; ++g) {
          __m512 m0 = zero, m1 = zero;  // ReLU: the pooled rows start at 0
          for (int r = g * 8; r < g * 8 + 8; ++r) {
            m0 = _mm512_max_ps(m0, _mm512_add_ps(_mm512_load_ps(buf + r * 32), bias0));
            m1 = _mm512_max_ps(m1, _mm512_add_ps(_mm512_load_ps(buf + r * 32 + 16), bias1));
          }
          float* dst = o.pooled + o.owner[(r0 + g * 8) / 8] * o.ldp + n0;
          _mm512_storeu_ps(dst, _mm512_max_ps(_mm512_loadu_ps(dst), m0));
          _mm512_storeu_ps(dst + 16, _mm512_max_ps(_mm512_loadu_ps(dst + 16), m1));
        }
        continue;
      }
      for (int r = 0; r < 32; ++r) {
        __m512 v0 = _mm512_add_ps(_mm512_load_ps(buf + r * 32), bias0);
        __m512 v1 = _mm512_add_ps(_mm512_load_ps(buf + r * 32 + 16), bias1);
        if (relu_) v0 = _mm512_max_ps(v0, zero), v1 = _mm512_max_ps(v1, zero);
        const int64_t row = r0 + r;
        if (o.kind == AmxOut::F32) {
          _mm512_storeu_ps(o.y + row * o.ldy + n0, v0);
          _mm512_storeu_ps(o.y + row * o.ldy + n0 + 16, v1);
        } else {
          const int64_t at = row * o.ys.ld + n0;
          split32(v0, v1, o.ys.h + at, o.ys.m + at, o.ys.l + at);
        }
      }
    }
  }
}
#else
void AmxLinear::run(const BF16Split&, int, const AmxOut&) const {
  throw std::logic_error("AmxLinear::run: built without AMX support");
}
#endif

}  // namespace mmism
