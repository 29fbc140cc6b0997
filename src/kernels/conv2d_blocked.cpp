// Blocked direct convolution: the path of every non-1x1 conv with stride <= 2 (RegNet's grouped
// 3x3 with group width 16, the 3-channel stem, the dense 3x3 convs of the heads) and, in a
// per-channel form, of depthwise convs. Compared with im2col + GEMM it never builds the 9x
// larger column matrix and never packs tiny per-group matrices.
//
// The input is first copied into scratch as zero/reflect-padded planes, split into stride x
// stride phases (plane[py][px][i][j] = padded[i*s + py][j*s + px]). In that layout every tap of
// every output pixel is one contiguous vector load at a fixed offset from the output's flat
// index o = oy * Wq + ox (ox runs over the whole phase width Wq; the extra columns are computed
// and dropped). A register tile holds 8 output channels x V packets of pixels; each step loads V
// input packets and broadcasts 8 weights.
#include <algorithm>
#include <cstring>

#include "kernels/act_packet.h"
#include "kernels/conv2d_impl.h"
#include "kernels/parallel.h"

namespace mmism {
namespace conv_impl {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kOcb = 8;  // output channels per register tile
constexpr int kMaxV = 3;  // pixel packets per register tile
constexpr int kMaxTapOffsets = 4096;  // (in_c / groups) * kh * kw
// Output maps up to this many pixels use channel tiles when the group allows (RegNet 24x32,
// 12x16 and 6x8) ...
constexpr int64_t kChannelTileMaxPixels = 1024;
constexpr int kChannelTileMinK = 1000;  // ... and so do reductions at least this long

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

// Offset of every (ci, tap) input vector from a group's first plane at the same flat pixel.
void tap_offsets(const Conv2d::Spec& s, const Geometry& g, int64_t* tap_off) {
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  const int cin_g = s.in_c / s.groups;
  for (int ci = 0; ci < cin_g; ++ci)
    for (int ky = 0; ky < s.kh; ++ky)
      for (int kx = 0; kx < s.kw; ++kx) {
        const int ry = ky * s.dilation, rx = kx * s.dilation;
        const int phase = (ry % g.s) * g.s + rx % g.s;
        tap_off[(ci * s.kh + ky) * s.kw + kx] =
            ci * ch_stride + phase * g.plane + (ry / g.s) * g.Wq + rx / g.s;
      }
}

// One register tile: 8 output channels x V packets starting at flat pixel p0 of group g.
template <int V>
void tile_kernel(const float* planes, const int64_t* tap_off, int cin_g, int taps, const float* w,
                 int64_t wstep, const float* bias8, Act act, float* tile_out) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(bias8[o]);
  for (int ci = 0; ci < cin_g; ++ci) {
    for (int t = 0; t < taps; ++t) {
      const float* src = planes + tap_off[ci * taps + t];
      Packet x[V];
      for (int v = 0; v < V; ++v) x[v] = ploadu<Packet>(src + v * kP);
      for (int o = 0; o < kOcb; ++o) {
        const Packet wv = pset1<Packet>(w[o]);
        for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, x[v], acc[o][v]);
      }
      w += wstep;
    }
  }
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(tile_out + o * V * kP + v * kP, kern::act_packet(act, acc[o][v]));
}

// dst[j] = padded_row[j*s + px] for j < Wq, where padded_row is `row` with `pad` cells of
// zero or reflection on both sides (cells past the padded width are zero).
void fill_phase_row(float* dst, const float* row, int W, int pad, int s, int px, int Wq,
                    bool reflect) {
  const int Wp = W + 2 * pad;
  // j with 0 <= j*s + px - pad < W: the interior copy.
  int lo = px >= pad ? 0 : (pad - px + s - 1) / s;
  int hi = (W - 1 + pad - px) < 0 ? 0 : (W - 1 + pad - px) / s + 1;
  lo = std::min(lo, Wq);
  hi = std::max(lo, std::min(hi, Wq));
  for (int j = 0; j < lo; ++j) dst[j] = reflect ? row[reflect_index(j * s + px - pad, W)] : 0.f;
  const float* r = row + px - pad;
  if (s == 1) {
    std::memcpy(dst + lo, r + lo, sizeof(float) * size_t(hi - lo));
  } else if (s == 2) {  // constant stride: vectorises to shuffles
    for (int j = lo; j < hi; ++j) dst[j] = r[2 * j];
  } else {
    for (int j = lo; j < hi; ++j) dst[j] = r[j * s];
  }
  for (int j = hi; j < Wq; ++j) {
    const int xp = j * s + px;
    dst[j] = (reflect && xp < Wp) ? row[reflect_index(xp - pad, W)] : 0.f;
  }
}

// Zero padding: clear the channel's planes in one go, then copy each input row once into its
// phase rows (no per-row padding logic).
void build_planes_zero_pad(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch,
                           int c0, int c1) {
  const int H = in.h, W = in.w, S = g.s, pad = s.pad;
  const int64_t ch_floats = int64_t(S) * S * g.plane;
  int lo[2], hi[2];  // per column phase: j range whose source column is inside the row
  for (int px = 0; px < S; ++px) {
    lo[px] = px >= pad ? 0 : (pad - px + S - 1) / S;
    hi[px] = (W - 1 + pad - px) < 0 ? 0 : (W - 1 + pad - px) / S + 1;
    lo[px] = std::min(lo[px], g.Wq);
    hi[px] = std::max(lo[px], std::min(hi[px], g.Wq));
  }
  for (int c = c0; c < c1; ++c) {
    float* ch = scratch + int64_t(c) * ch_floats;
    if (S == 1) {
      // Zero only what the row copies below leave: the pad rows, the pad columns, the slack.
      const int64_t top = int64_t(pad) * g.Wq, body_end = int64_t(pad + H) * g.Wq;
      std::memset(ch, 0, sizeof(float) * size_t(top));
      for (int i = pad; i < pad + H; ++i) {
        float* d = ch + int64_t(i) * g.Wq;
        for (int j = 0; j < lo[0]; ++j) d[j] = 0.f;
        for (int j = hi[0]; j < g.Wq; ++j) d[j] = 0.f;
      }
      std::memset(ch + body_end, 0, sizeof(float) * size_t(ch_floats - body_end));
    } else {
      std::memset(ch, 0, sizeof(float) * size_t(ch_floats));
    }
    const float* ip = in.channel(c);
    for (int y = 0; y < H; ++y) {
      const int yp = y + pad, py = yp % S, i = yp / S;
      const float* row = ip + int64_t(y) * W;
      if (S == 1) {
        kern::copy_floats(ch + int64_t(i) * g.Wq + lo[0], row + lo[0] - pad, hi[0] - lo[0]);
      } else if (W >= 64) {  // long rows: one vectorised stride-2 gather per phase
        for (int px = 0; px < 2; ++px) {
          float* d = ch + int64_t(py * 2 + px) * g.plane + int64_t(i) * g.Wq;
          const float* r = row + px - pad;
          for (int j = lo[px]; j < hi[px]; ++j) d[j] = r[2 * j];
        }
      } else {
        // Short rows: one scalar pass, even padded columns to phase 0 and odd ones to phase 1
        // (the two strided loops would spend their time in prologues and epilogues).
        float* d[2] = {ch + int64_t(py * 2) * g.plane + int64_t(i) * g.Wq,
                       ch + int64_t(py * 2 + 1) * g.plane + int64_t(i) * g.Wq};
        for (int x = 0; x < W; ++x) {
          const int xp = x + pad;
          d[xp & 1][xp >> 1] = row[x];  // xp < Wp, so xp / 2 < Wq
        }
      }
    }
  }
}

void build_planes(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch,
                  int c0, int c1) {
  const bool reflect = s.pad_mode == PadMode::Reflect;
  if (!reflect) {
    build_planes_zero_pad(s, g, in, scratch, c0, c1);
    return;
  }
  const int H = in.h, W = in.w, Hp = H + 2 * s.pad;
  for (int c = c0; c < c1; ++c) {
    const float* ip = in.channel(c);
    for (int py = 0; py < g.s; ++py)
      for (int px = 0; px < g.s; ++px) {
        float* dst = scratch + (int64_t(c) * g.s * g.s + py * g.s + px) * g.plane;
        for (int i = 0; i < g.Hq; ++i) {
          float* d = dst + int64_t(i) * g.Wq;
          const int yp = i * g.s + py;  // padded row
          const int y = yp - s.pad;
          if (yp >= Hp || ((y < 0 || y >= H) && !reflect)) {
            std::memset(d, 0, sizeof(float) * size_t(g.Wq));
            continue;
          }
          fill_phase_row(d, ip + int64_t(reflect_index(y, H)) * W, W, s.pad, g.s, px, g.Wq, reflect);
        }
        std::memset(dst + int64_t(g.Hq) * g.Wq, 0, sizeof(float) * size_t(g.plane - int64_t(g.Hq) * g.Wq));
      }
  }
}

}  // namespace

bool blocked_supports(const Conv2d::Spec& s) {
  return s.stride <= 2 && (s.in_c / s.groups) * s.kh * s.kw <= kMaxTapOffsets;
}

namespace {

// [g][ob][ci][tap][block], output channels past the group's end padded with zeros.
void pack_blocks(const Conv2d::Spec& s, const std::vector<float>& w, int block, float* p) {
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, taps = s.kh * s.kw;
  const int nob = (cout_g + block - 1) / block;
  for (int g = 0; g < G; ++g)
    for (int ob = 0; ob < nob; ++ob)
      for (int ci = 0; ci < cin_g; ++ci)
        for (int t = 0; t < taps; ++t)
          for (int o = 0; o < block; ++o) {
            const int oc = ob * block + o;
            p[((((size_t(g) * nob + ob) * cin_g + ci) * taps + t) * block) + o] =
                oc < cout_g ? w[((size_t(g) * cout_g + oc) * cin_g + ci) * taps + t] : 0.f;
          }
}

}  // namespace

bool channel_tile_supports(const Conv2d::Spec& s) {
  return blocked_supports(s) && (s.out_c / s.groups) % kP == 0;  // stride 1 or 2 (blocked)
}

namespace {

// With channel tiles, one packed copy serves both schemes when a packet holds whole 8-channel
// blocks: pixel tiles then read 8 of the packet's channels per step (weight step kP).
bool shared_layout(const Conv2d::Spec& s) { return channel_tile_supports(s) && kP % kOcb == 0; }

size_t pixel_tile_floats(const Conv2d::Spec& s) {
  if (shared_layout(s)) return 0;
  return size_t(s.groups) * oc_blocks(s) * (s.in_c / s.groups) * s.kh * s.kw * kOcb;
}

}  // namespace

std::vector<float> pack_blocked_weight(const Conv2d::Spec& s, const std::vector<float>& w) {
  // The pixel-tile layout (unless shared), then the channel-tile layout (when supported).
  const size_t a = pixel_tile_floats(s);
  const size_t b = channel_tile_supports(s) ? size_t(s.out_c) * (s.in_c / s.groups) * s.kh * s.kw : 0;
  std::vector<float> p(a + b, 0.f);
  if (a) pack_blocks(s, w, kOcb, p.data());
  if (b) pack_blocks(s, w, kP, p.data() + a);
  return p;
}

size_t blocked_scratch_floats(const Conv2d::Spec& s, int in_h, int in_w, int out_h, int out_w) {
  if (out_h <= 0 || out_w <= 0) return 0;
  const Geometry g = geometry(s, in_h, in_w, out_h, out_w);
  return size_t(s.in_c) * g.s * g.s * size_t(g.plane);
}

namespace {

// Pixel tiles (8 output channels x V packets of flat pixels), see the top of the file.
void pixel_tile_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed,
                     const float* bias, ConstCHW in, CHW out, float* scratch, int threads) {
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, nob = oc_blocks(s);
  const int ow = out.w, taps = g.taps;
  const int64_t items = int64_t(G) * nob * g.n_tiles;
  const int64_t wblock = int64_t(cin_g) * taps * kOcb;
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  const bool shared = shared_layout(s);
  const int64_t wstep = shared ? kP : kOcb;
  const bool par = threads > 1 && items > 1;
#pragma omp parallel num_threads(kern::team(threads)) if (par)
  {
    const int nt = kern::team_size(), t = kern::thread_index();
    build_planes(s, g, in, scratch, int(int64_t(s.in_c) * t / nt), int(int64_t(s.in_c) * (t + 1) / nt));
#pragma omp barrier
    int64_t tap_off[kMaxTapOffsets];
    tap_offsets(s, g, tap_off);
    alignas(64) float tile[kOcb * kMaxV * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
    const int64_t i0 = items * t / nt, i1 = items * (t + 1) / nt;
    for (int64_t it = i0; it < i1; ++it) {
      // Output-channel blocks innermost: the second block finds the tile's input in L1.
      const int ob = int(it % nob);
      const int tile_i = int((it / nob) % g.n_tiles);
      const int grp = int(it / (int64_t(g.n_tiles) * nob));
      const int p0 = tile_i * g.tile;
      const float* planes = scratch + int64_t(grp) * cin_g * ch_stride + p0;
      const float* w;
      if (shared) {  // ob-th 8-channel half of a packet block of the channel-tile layout
        constexpr int per = kP >= kOcb ? kP / kOcb : 1;  // shared implies kP % kOcb == 0
        w = packed + (int64_t(grp) * (nob / per) + ob / per) * wblock * per + (ob % per) * kOcb;
      } else {
        w = packed + (int64_t(grp) * nob + ob) * wblock;
      }
      float bias8[kOcb];
      for (int o = 0; o < kOcb; ++o) {
        const int oc_g = ob * kOcb + o;
        bias8[o] = oc_g < cout_g ? bias[grp * cout_g + oc_g] : 0.f;
      }
      switch (g.V) {
        case 1: tile_kernel<1>(planes, tap_off, cin_g, taps, w, wstep, bias8, s.act, tile); break;
        case 2: tile_kernel<2>(planes, tap_off, cin_g, taps, w, wstep, bias8, s.act, tile); break;
        default: tile_kernel<3>(planes, tap_off, cin_g, taps, w, wstep, bias8, s.act, tile); break;
      }
      // Scatter the valid pixels of the tile (bias and activation applied) into the output rows.
      const int p1 = std::min(p0 + g.tile, g.n_flat);
      const int oy0 = p0 / g.Wq, ox0 = p0 % g.Wq;
      for (int o = 0; o < kOcb; ++o) {
        const int oc_g = ob * kOcb + o;
        if (oc_g >= cout_g) break;
        const int oc = grp * cout_g + oc_g;
        const float* sp = tile + o * g.tile;
        float* op = out.channel(oc);
        int oy = oy0, ox = ox0;
        for (int p = p0; p < p1; ++oy, ox = 0) {
          const int row_left = g.Wq - ox;                 // flat cells left in this phase row
          const int n = std::min(std::min(p1 - p, row_left), ow - ox);  // valid ones
          if (n > 0)
            kern::copy_floats(op + int64_t(oy) * ow + ox, sp + (p - p0), n);
          p += row_left;
        }
      }
    }
  }
}

// Channel tiles: one packet of output channels (a whole RegNet group of 16 on AVX-512) x R rows
// x 8 columns of output pixels. Only real output pixels are computed and written, so small
// maps (RegNet's last stages, 12x16 and 6x8) lose nothing to the pad columns of the flat
// layout. Each step loads one weight packet and broadcasts R*8 input values.
constexpr int kCols8 = 8;
constexpr int kMaxRows = 3;

template <int R, int S>
void channel_tile(const float* base, int64_t Wp, const int64_t* tap_off, int cin_g, int taps,
                  const float* w, const float* bias_p, Act act, float* tile) {
  using namespace Eigen::internal;
  Packet acc[R][kCols8];
  const Packet b = ploadu<Packet>(bias_p);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < kCols8; ++c) acc[r][c] = b;
  const int steps = cin_g * taps;
  for (int st = 0; st < steps; ++st) {
    const float* src = base + tap_off[st];
    const Packet wv = ploadu<Packet>(w);
    w += kP;
    for (int r = 0; r < R; ++r) {
      const float* row = src + r * S * Wp;
      for (int c = 0; c < kCols8; ++c) acc[r][c] = pmadd(pset1<Packet>(row[c * S]), wv, acc[r][c]);
    }
  }
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < kCols8; ++c) pstoreu(tile + (r * kCols8 + c) * kP, kern::act_packet(act, acc[r][c]));
}

// Broadcasts need no contiguous vectors, so channel tiles read plain padded planes (no
// stride-phase split: the copy is a row memcpy even for stride 2) with the stride in the
// addressing.
Geometry padded_geometry(const Conv2d::Spec& s, int H, int W) {
  Geometry g;
  g.s = 1;
  g.Hq = H + 2 * s.pad;
  g.Wq = W + 2 * s.pad;
  g.V = 1;
  g.tile = kP;
  g.n_flat = 0;
  g.n_tiles = 0;
  g.plane = (int64_t(g.Hq) * g.Wq + 15) / 16 * 16;
  g.taps = s.kh * s.kw;
  return g;
}

void channel_tile_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                       CHW out, float* scratch, int threads) {
  const Geometry g = padded_geometry(s, in.h, in.w);
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, nob = cout_g / kP;
  const int oh = out.h, ow = out.w, taps = g.taps, S = s.stride;
  const int row_blocks = (oh + kMaxRows - 1) / kMaxRows, col_blocks = (ow + kCols8 - 1) / kCols8;
  const int64_t items = int64_t(G) * nob * row_blocks * col_blocks;
  const int64_t wblock = int64_t(cin_g) * taps * kP;
  const bool par = threads > 1 && items > 1;
#pragma omp parallel num_threads(kern::team(threads)) if (par)
  {
    const int nt = kern::team_size(), t = kern::thread_index();
    build_planes(s, g, in, scratch, int(int64_t(s.in_c) * t / nt), int(int64_t(s.in_c) * (t + 1) / nt));
#pragma omp barrier
    int64_t tap_off[kMaxTapOffsets];
    for (int ci = 0; ci < cin_g; ++ci)
      for (int ky = 0; ky < s.kh; ++ky)
        for (int kx = 0; kx < s.kw; ++kx)
          tap_off[(ci * s.kh + ky) * s.kw + kx] =
              ci * g.plane + int64_t(ky * s.dilation) * g.Wq + kx * s.dilation;
    alignas(64) float tile[kMaxRows * kCols8 * kP];
    const int64_t i0 = items * t / nt, i1 = items * (t + 1) / nt;
    for (int64_t it = i0; it < i1; ++it) {
      const int ob = int(it % nob);
      const int cb = int((it / nob) % col_blocks);
      const int rb = int((it / (int64_t(nob) * col_blocks)) % row_blocks);
      const int grp = int(it / (int64_t(nob) * col_blocks * row_blocks));
      const int oy0 = rb * kMaxRows, rows = std::min(kMaxRows, oh - oy0);
      // The last column block ends at ow, overlapping the previous one (same values).
      const int ox0 = std::max(0, std::min(cb * kCols8, ow - kCols8));
      const float* base = scratch + int64_t(grp) * cin_g * g.plane + int64_t(oy0) * S * g.Wq + int64_t(ox0) * S;
      const float* w = packed + (int64_t(grp) * nob + ob) * wblock;
      const float* bp = bias + grp * cout_g + ob * kP;
      const int variant = (rows - 1) * 2 + (S == 2);
      switch (variant) {
        case 0: channel_tile<1, 1>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
        case 1: channel_tile<1, 2>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
        case 2: channel_tile<2, 1>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
        case 3: channel_tile<2, 2>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
        case 4: channel_tile<3, 1>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
        default: channel_tile<3, 2>(base, g.Wq, tap_off, cin_g, taps, w, bp, s.act, tile); break;
      }
      const int cols = std::min(kCols8, ow - ox0);
      for (int o = 0; o < kP; ++o) {
        float* op = out.channel(grp * cout_g + ob * kP + o) + int64_t(oy0) * ow + ox0;
        for (int r = 0; r < rows; ++r)
          for (int c = 0; c < cols; ++c) op[r * ow + c] = tile[(r * kCols8 + c) * kP + o];
      }
    }
  }
}

}  // namespace

bool channel_tile_preferred(const Conv2d::Spec& s, int out_h, int out_w) {
  if (!channel_tile_supports(s) || out_w < kCols8) return false;
  // Measured (bench_kernels dense_kernel/ and grouped_kernel/): channel tiles win with stride 2
  // (no phase split to build), on small maps (no pad columns computed) and on long reductions;
  // pixel tiles win on large stride-1 maps with short reductions (K = 144 or 576 at 48x64+).
  const int k = (s.in_c / s.groups) * s.kh * s.kw;
  return s.stride == 2 || int64_t(out_h) * out_w <= kChannelTileMaxPixels || k >= kChannelTileMinK;
}

void blocked_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                  CHW out, float* scratch, int threads, BlockedScheme scheme) {
  const Geometry g = geometry(s, in.h, in.w, out.h, out.w);
  if (scheme == BlockedScheme::Auto)
    scheme = channel_tile_preferred(s, out.h, out.w) ? BlockedScheme::ChannelTiles : BlockedScheme::PixelTiles;
  if (scheme == BlockedScheme::ChannelTiles && channel_tile_supports(s) && out.w >= kCols8)
    channel_tile_conv(s, packed + pixel_tile_floats(s), bias, in, out, scratch, threads);
  else
    pixel_tile_conv(s, g, packed, bias, in, out, scratch, threads);
}

// Depthwise (groups == in_c == out_c): each thread builds a channel's planes and convolves it
// right away while they are in L1/L2; a tile is V packets of pixels, one FMA per tap per packet.
template <int V>
void depthwise_channel(const Conv2d::Spec& s, const Geometry& g, const float* planes,
                       const int64_t* tap_off, const float* w, float b, CHW out, int c) {
  using namespace Eigen::internal;
  const int ow = out.w, tile = V * kP;
  float* op = out.channel(c);
  alignas(64) float buf[V * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
  for (int p0 = 0; p0 < g.n_flat; p0 += tile) {
    Packet acc[V];
    for (int v = 0; v < V; ++v) acc[v] = pset1<Packet>(b);
    for (int t = 0; t < g.taps; ++t) {
      const Packet wv = pset1<Packet>(w[t]);
      const float* src = planes + tap_off[t] + p0;
      for (int v = 0; v < V; ++v) acc[v] = pmadd(wv, ploadu<Packet>(src + v * kP), acc[v]);
    }
    for (int v = 0; v < V; ++v) pstoreu(buf + v * kP, kern::act_packet(s.act, acc[v]));
    const int p1 = std::min(p0 + tile, g.n_flat);
    int oy = p0 / g.Wq, ox = p0 % g.Wq;
    for (int p = p0; p < p1; ++oy, ox = 0) {
      const int row_left = g.Wq - ox;
      const int n = std::min(std::min(p1 - p, row_left), ow - ox);
      if (n > 0) kern::copy_floats(op + int64_t(oy) * ow + ox, buf + (p - p0), n);
      p += row_left;
    }
  }
}

void depthwise_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                    CHW out, float* scratch, int threads) {
  const Geometry g = geometry(s, in.h, in.w, out.h, out.w);
  if (g.taps > kMaxTapOffsets) return;  // excluded by blocked_supports
  int64_t tap_off[kMaxTapOffsets];
  for (int ky = 0; ky < s.kh; ++ky)
    for (int kx = 0; kx < s.kw; ++kx) {
      const int ry = ky * s.dilation, rx = kx * s.dilation;
      tap_off[ky * s.kw + kx] = int64_t((ry % g.s) * g.s + rx % g.s) * g.plane + (ry / g.s) * g.Wq + rx / g.s;
    }
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  const bool par = threads > 1 && in.numel() >= (1 << 13);
#pragma omp parallel for num_threads(kern::team(threads)) schedule(static) if (par)
  for (int c = 0; c < s.in_c; ++c) {
    build_planes(s, g, in, scratch, c, c + 1);
    const float* planes = scratch + c * ch_stride;
    const float* w = weight + int64_t(c) * g.taps;
    const float b = bias[c];
    switch (g.V) {
      case 1: depthwise_channel<1>(s, g, planes, tap_off, w, b, out, c); break;
      case 2: depthwise_channel<2>(s, g, planes, tap_off, w, b, out, c); break;
      default: depthwise_channel<3>(s, g, planes, tap_off, w, b, out, c); break;
    }
  }
}

}  // namespace conv_impl
}  // namespace mmism
