// Blocked direct convolution for grouped convs with many small groups (RegNet's 3x3, group
// width 16) and dense convs with a tiny reduction (the 3-channel stem), where im2col + GEMM
// would spend its time on packing tiny matrices.
//
// The input is first copied into scratch as zero/reflect-padded planes, split into stride x
// stride phases (plane[py][px][i][j] = padded[i*s + py][j*s + px]). In that layout every tap of
// every output pixel is one contiguous vector load at a fixed offset from the output's flat
// index o = oy * Wq + ox (ox runs over the whole phase width Wq; the extra columns are computed
// and dropped). A register tile holds 8 output channels x V packets of pixels; each step loads V
// input packets and broadcasts 8 weights.
#include <algorithm>
#include <cstring>

#include <Eigen/Core>

#include "kernels/conv2d_impl.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace mmism {
namespace conv_impl {
namespace {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kP = Eigen::internal::packet_traits<float>::size;
constexpr int kOcb = 8;  // output channels per register tile
constexpr int kMaxV = 3;  // pixel packets per register tile
constexpr int kMaxTapOffsets = 4096;  // (in_c / groups) * kh * kw

inline int reflect_index(int i, int n) {
  if (i < 0) i = -i;
  if (i >= n) i = 2 * (n - 1) - i;
  return i;
}

struct Geometry {
  int s, Hq, Wq;     // stride, phase plane rows and columns
  int V, tile;       // packets per tile, pixels per tile
  int n_flat;        // oh * Wq output flat indices that can be valid
  int n_tiles;
  int64_t plane;     // floats per phase plane (with slack for the last tile's reads)
  int taps;
};

// Pixel packets per tile: the fewest wasted pixels, ties to the wider tile.
int choose_v(int n_flat) {
  int best = 1;
  int64_t best_cost = INT64_MAX;
  for (int v = 1; v <= kMaxV; ++v) {
    const int64_t t = int64_t(v) * kP;
    // Narrow tiles reload the 8 weights for fewer FMAs: charge (8 + v) / (8 v) per pixel.
    const int64_t px = (n_flat + t - 1) / t * t;
    const int64_t cost = px * (kOcb + v) * 64 / (kOcb * v);
    if (cost < best_cost) best_cost = cost, best = v;
  }
  return best;
}

Geometry geometry(const Conv2d::Spec& s, int H, int W, int oh, int ow) {
  Geometry g;
  g.s = s.stride;
  const int Hp = H + 2 * s.pad, Wp = W + 2 * s.pad;
  g.Hq = (Hp + g.s - 1) / g.s;
  g.Wq = (Wp + g.s - 1) / g.s;
  g.n_flat = oh * g.Wq;
  g.V = choose_v(g.n_flat);
  g.tile = g.V * kP;
  g.n_tiles = (g.n_flat + g.tile - 1) / g.tile;
  const int max_off = ((s.kh - 1) * s.dilation / g.s) * g.Wq + (s.kw - 1) * s.dilation / g.s;
  g.plane = std::max<int64_t>(int64_t(g.Hq) * g.Wq, int64_t(g.n_tiles) * g.tile + max_off);
  g.plane = (g.plane + 15) / 16 * 16;
  g.taps = s.kh * s.kw;
  return g;
}

int oc_blocks(const Conv2d::Spec& s) { return (s.out_c / s.groups + kOcb - 1) / kOcb; }

// One register tile: 8 output channels x V packets starting at flat pixel p0 of group g.
template <int V>
void tile_kernel(const float* planes, const int64_t* tap_off, int cin_g, int taps, const float* w,
                 float* tile_out) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(0.f);
  for (int ci = 0; ci < cin_g; ++ci) {
    for (int t = 0; t < taps; ++t) {
      const float* src = planes + tap_off[ci * taps + t];
      Packet x[V];
      for (int v = 0; v < V; ++v) x[v] = ploadu<Packet>(src + v * kP);
      for (int o = 0; o < kOcb; ++o) {
        const Packet wv = pset1<Packet>(w[o]);
        for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, x[v], acc[o][v]);
      }
      w += kOcb;
    }
  }
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(tile_out + o * V * kP + v * kP, acc[o][v]);
}

void build_planes(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch,
                  int c0, int c1) {
  const bool reflect = s.pad_mode == PadMode::Reflect;
  const int H = in.h, W = in.w, Hp = H + 2 * s.pad, Wp = W + 2 * s.pad;
  for (int c = c0; c < c1; ++c) {
    const float* ip = in.channel(c);
    for (int py = 0; py < g.s; ++py)
      for (int px = 0; px < g.s; ++px) {
        float* dst = scratch + (int64_t(c) * g.s * g.s + py * g.s + px) * g.plane;
        for (int i = 0; i < g.Hq; ++i) {
          float* d = dst + int64_t(i) * g.Wq;
          const int yp = i * g.s + py;  // padded row
          int y = yp - s.pad;
          if (yp >= Hp || ((y < 0 || y >= H) && !reflect)) {
            std::fill(d, d + g.Wq, 0.f);
            continue;
          }
          y = reflect_index(y, H);
          const float* row = ip + int64_t(y) * W;
          for (int j = 0; j < g.Wq; ++j) {
            const int xp = j * g.s + px;
            int x = xp - s.pad;
            if (xp >= Wp || ((x < 0 || x >= W) && !reflect))
              d[j] = 0.f;
            else
              d[j] = row[reflect_index(x, W)];
          }
        }
        std::fill(dst + int64_t(g.Hq) * g.Wq, dst + g.plane, 0.f);
      }
  }
}

}  // namespace

bool blocked_supports(const Conv2d::Spec& s) {
  return s.stride <= 2 && (s.in_c / s.groups) * s.kh * s.kw <= kMaxTapOffsets;
}

std::vector<float> pack_blocked_weight(const Conv2d::Spec& s, const std::vector<float>& w) {
  // [g][ob][ci][tap][8], output channels past the group's end padded with zeros.
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, taps = s.kh * s.kw;
  const int nob = oc_blocks(s);
  std::vector<float> p(size_t(G) * nob * cin_g * taps * kOcb, 0.f);
  for (int g = 0; g < G; ++g)
    for (int ob = 0; ob < nob; ++ob)
      for (int ci = 0; ci < cin_g; ++ci)
        for (int t = 0; t < taps; ++t)
          for (int o = 0; o < kOcb; ++o) {
            const int oc = ob * kOcb + o;
            if (oc >= cout_g) continue;
            p[((((size_t(g) * nob + ob) * cin_g + ci) * taps + t) * kOcb) + o] =
                w[((size_t(g) * cout_g + oc) * cin_g + ci) * taps + t];
          }
  return p;
}

size_t blocked_scratch_floats(const Conv2d::Spec& s, int in_h, int in_w, int out_h, int out_w) {
  if (out_h <= 0 || out_w <= 0) return 0;
  const Geometry g = geometry(s, in_h, in_w, out_h, out_w);
  return size_t(s.in_c) * g.s * g.s * size_t(g.plane);
}

void blocked_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                  CHW out, float* scratch, int threads) {
  const Geometry g = geometry(s, in.h, in.w, out.h, out.w);
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, nob = oc_blocks(s);
  const int ow = out.w, taps = g.taps;
  const int64_t items = int64_t(G) * nob * g.n_tiles;
  const int64_t wblock = int64_t(cin_g) * taps * kOcb;
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  const bool par = threads > 1 && items > 1;
#pragma omp parallel num_threads(threads) if (par)
  {
#ifdef _OPENMP
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
#else
    const int nt = 1, t = 0;
#endif
    build_planes(s, g, in, scratch, int(int64_t(s.in_c) * t / nt), int(int64_t(s.in_c) * (t + 1) / nt));
#pragma omp barrier
    // Tap offsets relative to a group's first plane (same for every group).
    int64_t tap_off[kMaxTapOffsets];
    {
      for (int ci = 0; ci < cin_g; ++ci)
        for (int ky = 0; ky < s.kh; ++ky)
          for (int kx = 0; kx < s.kw; ++kx) {
            const int ry = ky * s.dilation, rx = kx * s.dilation;
            const int phase = (ry % g.s) * g.s + rx % g.s;
            tap_off[ci * taps + ky * s.kw + kx] =
                ci * ch_stride + phase * g.plane + (ry / g.s) * g.Wq + rx / g.s;
          }
    }
    alignas(64) float tile[kOcb * kMaxV * kP];
    const int64_t i0 = items * t / nt, i1 = items * (t + 1) / nt;
    for (int64_t it = i0; it < i1; ++it) {
      const int tile_i = int(it % g.n_tiles);
      const int ob = int((it / g.n_tiles) % nob);
      const int grp = int(it / (int64_t(g.n_tiles) * nob));
      const int p0 = tile_i * g.tile;
      const float* planes = scratch + int64_t(grp) * cin_g * ch_stride + p0;
      const float* w = packed + (int64_t(grp) * nob + ob) * wblock;
      switch (g.V) {
        case 1: tile_kernel<1>(planes, tap_off, cin_g, taps, w, tile); break;
        case 2: tile_kernel<2>(planes, tap_off, cin_g, taps, w, tile); break;
        default: tile_kernel<3>(planes, tap_off, cin_g, taps, w, tile); break;
      }
      // Scatter the valid pixels of the tile into the output rows, with bias and activation.
      const int p1 = std::min(p0 + g.tile, g.n_flat);
      for (int o = 0; o < kOcb; ++o) {
        const int oc_g = ob * kOcb + o;
        if (oc_g >= cout_g) break;
        const int oc = grp * cout_g + oc_g;
        const float b = bias[oc];
        const float* tr = tile + o * g.tile;
        float* op = out.channel(oc);
        for (int p = p0; p < p1;) {
          const int oy = p / g.Wq, ox = p % g.Wq;
          const int seg_end = std::min(p1, (oy + 1) * g.Wq);  // end of this output row in the tile
          const int n = std::min(seg_end - p, ow - ox);
          if (n > 0) {
            float* d = op + int64_t(oy) * ow + ox;
            const float* sp = tr + (p - p0);
            if (s.act == Act::ReLU) {
              for (int k = 0; k < n; ++k) d[k] = std::max(sp[k] + b, 0.f);
            } else {
              for (int k = 0; k < n; ++k) d[k] = sp[k] + b;
              if (s.act != Act::None) apply_act(s.act, d, n, 1);
            }
          }
          p = seg_end;
        }
      }
    }
  }
}

}  // namespace conv_impl
}  // namespace mmism
