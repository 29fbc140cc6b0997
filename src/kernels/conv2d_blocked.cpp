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
#include <type_traits>

#include "src/kernels/act_packet.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/row_tiles.h"
#include "src/kernels/tile_fma.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace conv_impl {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kOcb = 8;  // output channels per register tile
constexpr int kMaxV = 3;  // pixel packets per register tile
// Tap offsets live on the stack, one flat table for a chunk of a group's input channels (the
// whole group unless (in_c / groups) * kh * kw is larger): one table load per step keeps the
// inner loop as short as a GEMM's.
constexpr int kMaxTapOffsets = 4096;
// Output maps up to this many pixels use channel tiles when the group allows (RegNet 24x32,
// 12x16 and 6x8) ...
constexpr int64_t kChannelTileMaxPixels = 1024;
constexpr int kChannelTileMinK = 1000;  // ... and so do reductions at least this long
// Dense stride-1 convs (the heads) use channel tiles only up to 12x16 outputs: at 24x32 pixel
// tiles measured faster for every shape of the depth head and the sparse-depth backbone, also
// for reductions past kChannelTileMinK (upconv2_0, K = 1152: 0.65 vs 0.72 ms at 1 thread).
constexpr int64_t kDenseChannelTileMaxPixels = 256;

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

// Input channels per tap-offset table.
int tap_chunk(const Conv2d::Spec& s) {
  return std::max(1, std::min(s.in_c / s.groups, kMaxTapOffsets / (s.kh * s.kw)));
}

// Offset of every (ci, tap) input vector, ci < chunk, from a chunk's first plane at the same
// flat pixel; the next chunk starts chunk * ch_stride further.
void tap_offsets(const Conv2d::Spec& s, const Geometry& g, int chunk, int64_t* tap_off) {
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  for (int ci = 0; ci < chunk; ++ci)
    for (int ky = 0; ky < s.kh; ++ky)
      for (int kx = 0; kx < s.kw; ++kx) {
        const int ry = ky * s.dilation, rx = kx * s.dilation;
        const int phase = (ry % g.s) * g.s + rx % g.s;
        tap_off[(ci * s.kh + ky) * s.kw + kx] =
            ci * ch_stride + phase * g.plane + (ry / g.s) * g.Wq + rx / g.s;
      }
}

// One register tile: 8 output channels x V packets starting at flat pixel p0 of group g, over
// `steps` (channel, tap) steps of one tap-offset chunk. Starts from bias8, or (bias8 == null)
// from the partial sums in tile_out; applies the activation only when `last`. The V packets are
// consecutive (Rows false) or at planes + off[v] (Rows: row tiles).
// noinline: inlined into the thread body, GCC spilled the accumulators every step (half the
// speed); as its own function they stay in registers.
template <int V, bool Rows>
__attribute__((noinline)) void tile_kernel(const float* planes, const int64_t* tap_off, int steps, const float* w, int64_t wstep,
                 const float* bias8, bool last, Act act, const int64_t* off, float* tile_out) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v)
      acc[o][v] = bias8 ? pset1<Packet>(bias8[o]) : ploadu<Packet>(tile_out + o * V * kP + v * kP);
  if constexpr (Rows) {
    int64_t o[V];  // in registers for the whole loop
    for (int v = 0; v < V; ++v) o[v] = off[v];
    for (int st = 0; st < steps; ++st, w += wstep) kern::tile_fma_step_at(planes + tap_off[st], o, w, acc);
  } else {
    for (int st = 0; st < steps; ++st, w += wstep) kern::tile_fma_step(planes + tap_off[st], w, acc);
  }
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v)
      pstoreu(tile_out + o * V * kP + v * kP, last ? kern::act_packet(act, acc[o][v]) : acc[o][v]);
}

// The j in [lo, hi) of a phase row (j < Wq) whose source column j*s + px - pad lies inside a row
// of W: the part copied from the input rather than padded.
void phase_row_interior(int W, int pad, int s, int px, int Wq, int* lo, int* hi) {
  *lo = px >= pad ? 0 : (pad - px + s - 1) / s;
  *hi = (W - 1 + pad - px) < 0 ? 0 : (W - 1 + pad - px) / s + 1;
  *lo = std::min(*lo, Wq);
  *hi = std::max(*lo, std::min(*hi, Wq));
}

// dst[j] = padded_row[j*s + px] for j < Wq, where padded_row is `row` with `pad` cells of
// zero or reflection on both sides (cells past the padded width are zero).
void fill_phase_row(float* dst, const float* row, int W, int pad, int s, int px, int Wq,
                    bool reflect) {
  const int Wp = W + 2 * pad;
  int lo, hi;
  phase_row_interior(W, pad, s, px, Wq, &lo, &hi);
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

// Planes up to this many floats are cleared whole before the row copies.
constexpr int64_t kSmallPlaneFloats = 1024;

// p[0 .. n) = 0, n a multiple of 16 (plane sizes are).
void zero_packets(float* p, int64_t n) {
  const Packet z = Eigen::internal::pset1<Packet>(0.f);
  for (int64_t i = 0; i < n; i += kP) Eigen::internal::pstoreu(p + i, z);
}

// Zero padding: clear the channel's planes in one go, then copy each input row once into its
// phase rows (no per-row padding logic).
void build_planes_zero_pad(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch,
                           int c0, int c1) {
  const int H = in.h, W = in.w, S = g.s, pad = s.pad;
  const int64_t ch_floats = int64_t(S) * S * g.plane;
  int lo[2], hi[2];  // per column phase: j range whose source column is inside the row
  for (int px = 0; px < S; ++px) phase_row_interior(W, pad, S, px, g.Wq, &lo[px], &hi[px]);
  for (int c = c0; c < c1; ++c) {
    float* ch = scratch + int64_t(c) * ch_floats;
    if (S == 1 && ch_floats <= kSmallPlaneFloats) {
      // Small planes (RegNet's 24x32 .. 6x8): packet stores over the whole plane cost less than
      // the memset calls and pad loops below; the row copies then overwrite the interior.
      zero_packets(ch, ch_floats);
    } else if (S == 1) {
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

// Inside kern::parallel: thread t of nt builds its share of the input channels' planes, then waits
// until every thread has built its share (any tile may read any channel).
void build_planes_share(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch,
                        int t, int nt) {
  build_planes(s, g, in, scratch, int(int64_t(s.in_c) * t / nt), int(int64_t(s.in_c) * (t + 1) / nt));
  kern::barrier();
}

// Copies the valid pixels of flat indices [p0, p1) (rows of Wq cells, of which the first ow are
// output pixels) from src (src[0] is flat index p0) into the output plane op.
void scatter_flat(const float* src, int p0, int p1, int Wq, int ow, float* op) {
  int oy = p0 / Wq, ox = p0 % Wq;
  for (int p = p0; p < p1; ++oy, ox = 0) {
    const int row_left = Wq - ox;                                  // flat cells left in this row
    const int n = std::min(std::min(p1 - p, row_left), ow - ox);  // valid ones
    if (n > 0) kern::copy_floats(op + int64_t(oy) * ow + ox, src + (p - p0), n);
    p += row_left;
  }
}

}  // namespace

bool blocked_supports(const Conv2d::Spec& s) {
  return s.stride <= 2 && s.kh * s.kw <= kMaxTapOffsets;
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

const float* pixel_tile_weights(const Conv2d::Spec& s, const float* packed, int grp, int ob, int64_t* wstep) {
  const int nob = oc_blocks(s);
  const int64_t wblock = int64_t(s.in_c / s.groups) * s.kh * s.kw * kOcb;
  if (shared_layout(s)) {  // ob-th 8-channel part of a packet block of the channel-tile layout
    constexpr int per = kP >= kOcb ? kP / kOcb : 1;  // shared implies kP % kOcb == 0
    *wstep = kP;
    return packed + (int64_t(grp) * (nob / per) + ob / per) * wblock * per + (ob % per) * kOcb;
  }
  *wstep = kOcb;
  return packed + (int64_t(grp) * nob + ob) * wblock;
}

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

// One pixel or row tile over all cin_g input channels, chunk by chunk of the tap-offset table
// (partial sums kept in `tile` between chunks).
template <bool Rows>
void tile_over_chunks(int V, const float* planes, int64_t ch_stride, const int64_t* tap_off, int chunk, int cin_g,
                      int taps, const float* w, int64_t wstep, const float* bias8, Act act, const int64_t* off,
                      float* tile) {
  for (int c0 = 0; c0 < cin_g; c0 += chunk) {
    const int steps = std::min(chunk, cin_g - c0) * taps;
    const float* pc = planes + int64_t(c0) * ch_stride;
    const float* wc = w + int64_t(c0) * taps * wstep;
    const float* b8 = c0 == 0 ? bias8 : nullptr;
    const bool last = c0 + chunk >= cin_g;
    switch (V) {
      case 1: tile_kernel<1, Rows>(pc, tap_off, steps, wc, wstep, b8, last, act, off, tile); break;
      case 2: tile_kernel<2, Rows>(pc, tap_off, steps, wc, wstep, b8, last, act, off, tile); break;
      default: tile_kernel<3, Rows>(pc, tap_off, steps, wc, wstep, b8, last, act, off, tile); break;
    }
  }
}

// What every thread of a tile walk (pixel, row or channel tiles) does first: builds its share of the
// planes (and waits for the others'), makes the tap-offset table, and takes its items [i0, i1)
// of `items`, in runs of split_unit.
struct ThreadStart {
  int64_t tap_off[kMaxTapOffsets];
  int chunk;
  int64_t i0, i1;
  ThreadStart(const Conv2d::Spec& s, const Geometry& g, ConstCHW in, float* scratch, int t, int nt,
              int64_t items, int64_t split_unit)
      : chunk(tap_chunk(s)) {
    build_planes_share(s, g, in, scratch, t, nt);
    tap_offsets(s, g, chunk, tap_off);
    const int64_t runs = items / split_unit;
    i0 = runs * t / nt * split_unit, i1 = runs * (t + 1) / nt * split_unit;
  }
};

// The bias of output-channel block ob of group grp (cout_g channels per group; 0 past its end).
void block_bias(const float* bias, int grp, int cout_g, int ob, float* bias8) {
  for (int o = 0; o < kOcb; ++o) {
    const int oc_g = ob * kOcb + o;
    bias8[o] = oc_g < cout_g ? bias[grp * cout_g + oc_g] : 0.f;
  }
}

// Pixel tiles (8 output channels x V packets of flat pixels), see the top of the file. Each
// thread makes its sink with make_sink() (a sink may hold per-thread state) and hands it every
// finished tile as sink(grp, ob, tile, p0, p1): kOcb rows of g.tile floats (bias and
// activation applied; the sink may change them) for the flat pixels [p0, p1) of output channels
// grp * cout_g + ob * kOcb + o. Items (tile, block) are split between threads in runs of
// split_unit (nob: each thread gets whole pixel tiles, every block of them in order).
template <class MakeSink>
void pixel_tile_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed, const float* bias,
                     ConstCHW in, float* scratch, int threads, int64_t split_unit, MakeSink&& make_sink) {
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G, nob = oc_blocks(s);
  const int taps = g.taps;
  const int64_t items = int64_t(G) * nob * g.n_tiles;
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  const bool par = threads > 1 && items > 1;
  kern::parallel(par ? threads : 1, [&](int t, int nt) {
    const ThreadStart ts(s, g, in, scratch, t, nt, items, split_unit);
    alignas(64) float tile[kOcb * kMaxV * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
    auto sink = make_sink();
    for (int64_t it = ts.i0; it < ts.i1; ++it) {
      // Output-channel blocks innermost: the second block finds the tile's input in L1.
      const int ob = int(it % nob);
      const int tile_i = int((it / nob) % g.n_tiles);
      const int grp = int(it / (int64_t(g.n_tiles) * nob));
      const int p0 = tile_i * g.tile;
      const float* planes = scratch + int64_t(grp) * cin_g * ch_stride + p0;
      int64_t wstep;
      const float* w = pixel_tile_weights(s, packed, grp, ob, &wstep);
      float bias8[kOcb];
      block_bias(bias, grp, cout_g, ob, bias8);
      tile_over_chunks<false>(g.V, planes, ch_stride, ts.tap_off, ts.chunk, cin_g, taps, w, wstep, bias8, s.act,
                              nullptr, tile);
      sink(grp, ob, static_cast<float*>(tile), p0, std::min(p0 + g.tile, g.n_flat));
    }
  });
}

// The plain output: the valid pixels of each tile's channels scattered into the output rows.
void pixel_tile_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed,
                     const float* bias, ConstCHW in, CHW out, float* scratch, int threads) {
  const int cout_g = s.out_c / s.groups;
  pixel_tile_conv(s, g, packed, bias, in, scratch, threads, 1, [&] {
    return [&](int grp, int ob, const float* tile, int p0, int p1) {
      for (int o = 0; o < kOcb; ++o) {
        const int oc_g = ob * kOcb + o;
        if (oc_g >= cout_g) break;
        scatter_flat(tile + o * g.tile, p0, p1, g.Wq, out.w, out.channel(grp * cout_g + oc_g));
      }
    };
  });
}

// Row tiles: on a map whose width is a whole number of packets (12x16 .. 96x128 with AVX-512)
// a tile is V packets of whole output rows in row-major order, so no pad column and no flat
// remainder is computed (flat tiles compute 240 cells for the 192 pixels of 12x16, 816 for the
// 768 of 24x32). The same (channel, tap) steps as the pixel tiles, from the same planes: bit for
// bit their output.
bool row_tiles_supported(const Conv2d::Spec& s, int out_w) {
  return s.groups == 1 && s.stride == 1 && out_w % kP == 0;
}

// Each finished tile goes to the thread's sink(ob, tile, q0, V) (make_sink as in pixel_tile_conv):
// kOcb rows of V * kP floats, packets q0 .. q0 + V of output channels ob * kOcb + o; items split
// in runs of split_unit.
template <class MakeSink>
void row_tile_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed, const float* bias, ConstCHW in,
                   int oh, int ow, float* scratch, int threads, int64_t split_unit, MakeSink&& make_sink) {
  const int nob = oc_blocks(s), ppr = ow / kP, packets = oh * ppr, V = std::min(kMaxV, packets);
  const int n_tiles = (packets + V - 1) / V;
  const int64_t items = int64_t(nob) * n_tiles;
  const bool par = threads > 1 && items > 1;
  kern::parallel(par ? threads : 1, [&](int t, int nt) {
    const ThreadStart ts(s, g, in, scratch, t, nt, items, split_unit);
    alignas(64) float tile[kOcb * kMaxV * kP];
    int64_t off[kMaxV];  // packet v's flat offset in the planes (row y, column x: y * Wq + x)
    auto sink = make_sink();
    for (int64_t it = ts.i0; it < ts.i1; ++it) {
      const int ob = int(it % nob);  // blocks innermost, as the pixel tiles
      // The last tile ends at the last packet, overlapping the one before (same values).
      const int q0 = std::min(int(it / nob) * V, packets - V);
      for (int v = 0; v < V; ++v) off[v] = int64_t((q0 + v) / ppr) * g.Wq + (q0 + v) % ppr * kP;
      int64_t wstep;
      const float* w = pixel_tile_weights(s, packed, 0, ob, &wstep);
      float bias8[kOcb];
      block_bias(bias, 0, s.out_c, ob, bias8);
      tile_over_chunks<true>(V, scratch, g.plane, ts.tap_off, ts.chunk, s.in_c, g.taps, w, wstep, bias8, s.act, off,
                             tile);
      sink(ob, static_cast<const float*>(tile), q0, V);
    }
  });
}

// The V packets from q0 of one channel's row of a row tile into its output plane (packet q is
// output floats [q * kP, (q + 1) * kP): rows are whole packets).
void store_row_packets(const float* src, int q0, int V, float* plane) {
  std::memcpy(plane + int64_t(q0) * kP, src, sizeof(float) * size_t(V) * kP);
}

void row_tile_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed, const float* bias,
                   ConstCHW in, CHW out, float* scratch, int threads) {
  row_tile_conv(s, g, packed, bias, in, out.h, out.w, scratch, threads, 1, [&] {
    return [&](int ob, const float* tile, int q0, int V) {
      for (int o = 0; o < kOcb && ob * kOcb + o < s.out_c; ++o)
        store_row_packets(tile + o * V * kP, q0, V, out.channel(ob * kOcb + o));
    };
  });
}

// One 8-channel block of a 1x1 tail on a pixel tile's slice (hidden: slice rows of V * kP
// floats) into buf (8 rows of V * kP): the pointwise kernel's arithmetic (pointwise_kernel.cpp:
// from the bias, one FMA per input channel in order, then the activation). noinline, as
// tile_kernel: inlined into the sink, the accumulators were spilled.
template <int V>
__attribute__((noinline)) void pointwise_tail_block(const float* hidden, int slice, const float* w,
                                                    const float* bias8, Act act, float* buf) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(bias8[o]);
  for (int k = 0; k < slice; ++k, w += kOcb) kern::tile_fma_step(hidden + k * V * kP, w, acc);
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(buf + o * V * kP + v * kP, kern::act_packet(act, acc[o][v]));
}

// A 1x1 tail on a tile's slice; store(row, plane) writes one channel's V * kP values of the
// tile into that channel's output plane.
template <int V, class Store>
void pointwise_tail_tile(const float* hidden, int slice, const PointwiseTail& tl, Store&& store) {
  alignas(64) float buf[kOcb * V * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
  const int nob = (tl.out_c + kOcb - 1) / kOcb;
  for (int ob = 0; ob < nob; ++ob) {
    const int n_oc = std::min(kOcb, tl.out_c - ob * kOcb);
    float bias8[kOcb];
    for (int o = 0; o < kOcb; ++o) bias8[o] = o < n_oc ? tl.bias[ob * kOcb + o] : 0.f;
    pointwise_tail_block<V>(hidden, slice, tl.packed + int64_t(ob) * slice * kOcb, bias8, tl.act, buf);
    for (int o = 0; o < n_oc; ++o) store(buf + o * V * kP, tl.out.channel(ob * kOcb + o));
  }
}

// This thread's slice of the current tile (V packets), gathered block by block: once the slice's
// last block is in, its tail runs and store(row, plane) writes the tail's channels.
struct TailSlice {
  alignas(64) float v[kMaxTailSlice * kMaxV * kP];
  template <class Store>
  void add(int ob, int blocks, int slice, const PointwiseTail* tails, const float* tile, int V, Store&& store) {
    std::memcpy(v + (ob % blocks) * kOcb * V * kP, tile, sizeof(float) * size_t(kOcb * V * kP));
    if (ob % blocks != blocks - 1) return;
    const PointwiseTail& tl = tails[ob / blocks];
    switch (V) {
      case 1: pointwise_tail_tile<1>(v, slice, tl, store); break;
      case 2: pointwise_tail_tile<2>(v, slice, tl, store); break;
      default: pointwise_tail_tile<3>(v, slice, tl, store); break;
    }
  }
};

}  // namespace

void pixel_tile_conv_tails(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                           int slice, const PointwiseTail* tails, float* scratch, int threads) {
  const int oh = tails[0].out.h, ow = tails[0].out.w;
  const Geometry g = geometry(s, in.h, in.w, oh, ow);
  const int blocks = slice / kOcb;  // pixel-tile blocks per slice
  if (row_tiles_supported(s, ow)) {  // as blocked_conv's Auto
    row_tile_conv(s, g, packed, bias, in, oh, ow, scratch, threads, oc_blocks(s), [&] {
      return [&, h = TailSlice{}](int ob, const float* tile, int q0, int V) mutable {
        h.add(ob, blocks, slice, tails, tile, V, [&](const float* row, float* plane) { store_row_packets(row, q0, V, plane); });
      };
    });
    return;
  }
  pixel_tile_conv(s, g, packed, bias, in, scratch, threads, oc_blocks(s), [&] {
    return [&, h = TailSlice{}](int, int ob, const float* tile, int p0, int p1) mutable {
      h.add(ob, blocks, slice, tails, tile, g.V,
            [&](const float* row, float* plane) { scatter_flat(row, p0, p1, g.Wq, ow, plane); });
    };
  });
}

namespace {

// Channel tiles: one packet of output channels (a whole RegNet group of 16 on AVX-512) x R rows
// x 8 columns of output pixels. Only real output pixels are computed and written, so small
// maps (RegNet's last stages, 12x16 and 6x8) lose nothing to the pad columns of the flat
// layout. Each step loads one weight packet and broadcasts R*8 input values.
constexpr int kCols8 = 8;
constexpr int kMaxRows = 3;

// The activation is a template argument (kern::with_act) and both loops run at least once
// (cin_g, chunk and taps are >= 1), so the accumulators stay in registers.
template <int R, int S, Act A>
__attribute__((noinline)) void channel_tile_act(const float* base, int64_t Wp, int64_t ch_stride,
                                                const int64_t* tap_off, int chunk, int cin_g, int taps,
                                                const float* w, const float* bias_p, float* tile) {
  using namespace Eigen::internal;
  Packet acc[R][kCols8];
  const Packet b = ploadu<Packet>(bias_p);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < kCols8; ++c) acc[r][c] = b;
  int c0 = 0;
  do {
    const int steps = std::min(chunk, cin_g - c0) * taps;
    int st = 0;
    do {
      const float* src = base + tap_off[st];
      const Packet wv = ploadu<Packet>(w);
      w += kP;
      for (int r = 0; r < R; ++r) {
        const float* row = src + r * S * Wp;
        for (int c = 0; c < kCols8; ++c) acc[r][c] = pmadd(pset1<Packet>(row[c * S]), wv, acc[r][c]);
      }
    } while (++st < steps);
    c0 += chunk;
    base += chunk * ch_stride;
  } while (c0 < cin_g);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < kCols8; ++c) pstoreu(tile + (r * kCols8 + c) * kP, kern::act_packet(A, acc[r][c]));
}

template <int R, int S>
void channel_tile(const float* base, int64_t Wp, int64_t ch_stride, const int64_t* tap_off, int chunk,
                  int cin_g, int taps, const float* w, const float* bias_p, Act act, float* tile) {
  kern::with_act(act, [&](auto a) {
    channel_tile_act<R, S, decltype(a)::value>(base, Wp, ch_stride, tap_off, chunk, cin_g, taps, w, bias_p, tile);
  });
}

// The tile's pixel-major packets (rows x kCols8 pixels, kP channels each) into kP output planes
// (op: the first channel's first pixel): kP pixels at a time through a kP x kP packet transpose,
// so each channel's run of pixels is stored whole instead of one scalar at a time. Channel tiles
// always write kCols8 columns (they need out_w >= kCols8; the last block overlaps the one before).
void scatter_channel_tile(const float* tile, int rows, float* op, int64_t plane, int ow) {
  using namespace Eigen::internal;
  constexpr int seg = kP < kCols8 ? kP : kCols8;  // pixels of one output row per store
  const int npix = rows * kCols8;
  for (int p0 = 0; p0 < npix; p0 += kP) {
    PacketBlock<Packet, kP> blk;
    for (int i = 0; i < kP; ++i) blk.packet[i] = pload<Packet>(tile + int64_t(std::min(p0 + i, npix - 1)) * kP);
    ptranspose(blk);  // blk.packet[o]: channel o at pixels p0 .. p0 + kP
    const int n = std::min(kP, npix - p0);
    for (int o = 0; o < kP; ++o) {
      alignas(64) float buf[kP];
      pstore(buf, blk.packet[o]);
      for (int i = 0; i < n; i += seg) {
        const int p = p0 + i;
        std::memcpy(op + o * plane + int64_t(p / kCols8) * ow + p % kCols8, buf + i, sizeof(float) * seg);
      }
    }
  }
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

// One channel tile: output channels [ob * kP, + kP) of group grp at output rows [oy0, oy0 + rows)
// (rows <= kMaxRows) and columns [ox0, ox0 + kCols8), from zero-padded planes (`planes`: the
// first input channel's padded row and column 0 of output row 0; rows of wp floats, channels
// ch_stride apart), scattered into out (output channel 0, planes of out_plane floats, rows of ow).
void channel_tile_at(const Conv2d::Spec& s, const float* packed, const float* bias, const float* planes,
                     int64_t wp, int64_t ch_stride, const int64_t* tap_off, int chunk, int grp, int ob,
                     int oy0, int rows, int ox0, float* out, int64_t out_plane, int ow, float* tile) {
  const int cin_g = s.in_c / s.groups, cout_g = s.out_c / s.groups, nob = cout_g / kP;
  const int taps = s.kh * s.kw, S = s.stride;
  const float* base = planes + int64_t(grp) * cin_g * ch_stride + int64_t(oy0) * S * wp + int64_t(ox0) * S;
  const float* w = packed + (int64_t(grp) * nob + ob) * int64_t(cin_g) * taps * kP;
  const float* bp = bias + grp * cout_g + ob * kP;
  const int variant = (rows - 1) * 2 + (S == 2);
  switch (variant) {
    case 0: channel_tile<1, 1>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
    case 1: channel_tile<1, 2>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
    case 2: channel_tile<2, 1>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
    case 3: channel_tile<2, 2>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
    case 4: channel_tile<3, 1>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
    default: channel_tile<3, 2>(base, wp, ch_stride, tap_off, chunk, cin_g, taps, w, bp, s.act, tile); break;
  }
  scatter_channel_tile(tile, rows, out + (grp * cout_g + ob * kP) * out_plane + int64_t(oy0) * ow + ox0,
                       out_plane, ow);
}

void channel_tile_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                       CHW out, float* scratch, int threads) {
  const Geometry g = padded_geometry(s, in.h, in.w);
  const int G = s.groups, nob = s.out_c / G / kP;
  const int oh = out.h, ow = out.w;
  const int row_blocks = (oh + kMaxRows - 1) / kMaxRows, col_blocks = (ow + kCols8 - 1) / kCols8;
  const int64_t items = int64_t(G) * nob * row_blocks * col_blocks;
  const bool par = threads > 1 && items > 1;
  kern::parallel(par ? threads : 1, [&](int t, int nt) {
    const ThreadStart ts(s, g, in, scratch, t, nt, items, 1);  // g.s == 1: channel stride g.plane
    alignas(64) float tile[kMaxRows * kCols8 * kP];
    for (int64_t it = ts.i0; it < ts.i1; ++it) {
      const int ob = int(it % nob);
      const int cb = int((it / nob) % col_blocks);
      const int rb = int((it / (int64_t(nob) * col_blocks)) % row_blocks);
      const int grp = int(it / (int64_t(nob) * col_blocks * row_blocks));
      const int oy0 = rb * kMaxRows, rows = std::min(kMaxRows, oh - oy0);
      // The last column block ends at ow, overlapping the previous one (same values).
      const int ox0 = std::max(0, std::min(cb * kCols8, ow - kCols8));
      channel_tile_at(s, packed, bias, scratch, g.Wq, g.plane, ts.tap_off, ts.chunk, grp, ob, oy0, rows, ox0,
                      out.data, out.plane(), ow, tile);
    }
  });
}

}  // namespace

bool channel_tile_preferred(const Conv2d::Spec& s, int out_h, int out_w) {
  if (!channel_tile_supports(s) || out_w < kCols8) return false;
  // Measured (bench_kernels dense_kernel/ and grouped_kernel/): channel tiles win with stride 2
  // (no phase split to build), on small maps (no pad columns computed) and on long reductions;
  // pixel tiles win on large stride-1 maps with short reductions (K = 144 or 576 at 48x64+).
  const int k = (s.in_c / s.groups) * s.kh * s.kw;
  const int64_t pixels = int64_t(out_h) * out_w;
  if (s.groups == 1 && s.stride == 1) return pixels <= kDenseChannelTileMaxPixels;
  return s.stride == 2 || pixels <= kChannelTileMaxPixels || k >= kChannelTileMinK;
}

void channel_tile_rows(const Conv2d::Spec& s, const float* packed, const float* bias, const float* planes,
                       int64_t wp, int64_t ch_stride, float* out, int64_t out_plane, int rows, int ow,
                       int g0, int g1) {
  Geometry g = padded_geometry(s, 1, 1);
  g.Wq = int(wp);
  g.plane = ch_stride;
  int64_t tap_off[kMaxTapOffsets];
  const int chunk = tap_chunk(s);
  tap_offsets(s, g, chunk, tap_off);
  alignas(64) float tile[kMaxRows * kCols8 * kP];
  const int nob = s.out_c / s.groups / kP, col_blocks = (ow + kCols8 - 1) / kCols8;
  packed += pixel_tile_floats(s);
  for (int grp = g0; grp < g1; ++grp)
    for (int oy0 = 0; oy0 < rows; oy0 += kMaxRows)
      for (int cb = 0; cb < col_blocks; ++cb)
        for (int ob = 0; ob < nob; ++ob)
          channel_tile_at(s, packed, bias, planes, wp, ch_stride, tap_off, chunk, grp, ob, oy0,
                          std::min(kMaxRows, rows - oy0), std::max(0, std::min(cb * kCols8, ow - kCols8)),
                          out, out_plane, ow, tile);
}

namespace {

// One output channel (Monodepth2's disparity convs, 16 -> 1): an 8-channel pixel tile would
// compute 7 zero channels, so this kernel (for the specs conv2d_one_channel.cpp does not take,
// and as its oracle) runs tiles of one channel x kOneV packets on the same
// planes (each step: one weight broadcast, kOneV loads and FMAs), the ragged end packet by packet.
constexpr int kOneV = 8;

template <int V>
__attribute__((noinline)) void one_channel_tile(const float* planes, const int64_t* tap_off, int steps,
                                                const float* w, int64_t wstep, float b, Act act,
                                                float* tile_out) {
  using namespace Eigen::internal;
  Packet acc[V];
  for (int v = 0; v < V; ++v) acc[v] = pset1<Packet>(b);
  for (int st = 0; st < steps; ++st, w += wstep) {
    const float* src = planes + tap_off[st];
    const Packet wv = pset1<Packet>(*w);
    for (int v = 0; v < V; ++v) acc[v] = pmadd(wv, ploadu<Packet>(src + v * kP), acc[v]);
  }
  for (int v = 0; v < V; ++v) pstoreu(tile_out + v * kP, kern::act_packet(act, acc[v]));
}

bool one_channel_supports(const Conv2d::Spec& s) {
  return s.out_c == 1 && s.in_c * s.kh * s.kw <= kMaxTapOffsets;  // out_c == 1 implies groups == 1
}

void one_channel_conv(const Conv2d::Spec& s, const Geometry& g, const float* packed, const float* bias,
                      ConstCHW in, CHW out, float* scratch, int threads) {
  const int tile = kOneV * kP;
  const int64_t items = (g.n_flat + tile - 1) / tile;
  const int steps = s.in_c * g.taps, ow = out.w;
  const bool par = threads > 1 && items > 1;
  kern::parallel(par ? threads : 1, [&](int t, int nt) {
    build_planes_share(s, g, in, scratch, t, nt);
    int64_t tap_off[kMaxTapOffsets];
    tap_offsets(s, g, s.in_c, tap_off);
    alignas(64) float buf[kOneV * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
    float* op = out.channel(0);
    const int64_t i0 = items * t / nt, i1 = items * (t + 1) / nt;
    for (int64_t it = i0; it < i1; ++it) {
      const int p0 = int(it * tile), p1 = std::min(p0 + tile, g.n_flat);
      if (p1 - p0 == tile) {
        one_channel_tile<kOneV>(scratch + p0, tap_off, steps, packed, kOcb, bias[0], s.act, buf);
      } else {  // ragged end: whole packets, still inside the plane's slack (g.tile % kP == 0)
        for (int p = p0; p < p1; p += kP)
          one_channel_tile<1>(scratch + p, tap_off, steps, packed, kOcb, bias[0], s.act, buf + (p - p0));
      }
      scatter_flat(buf, p0, p1, g.Wq, ow, op);
    }
  });
}

}  // namespace

void blocked_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                  CHW out, float* scratch, int threads, BlockedScheme scheme) {
  const Geometry g = geometry(s, in.h, in.w, out.h, out.w);
  if (scheme == BlockedScheme::Auto && one_channel_rows_supports(s)) {
    // As many threads as rings fit in the planes' scratch (all of them but on tiny maps).
    const int64_t fit = int64_t(blocked_scratch_floats(s, in.h, in.w, out.h, out.w) / one_channel_rows_floats(s, in.w));
    if (fit >= 1) {
      one_channel_rows_conv(s, packed, bias, in, out, scratch, int(std::min<int64_t>(threads, fit)));
      return;
    }
  }
  if (scheme == BlockedScheme::Auto && stem_rows_supports(s, out.w)) {
    const int64_t fit = int64_t(blocked_scratch_floats(s, in.h, in.w, out.h, out.w) / stem_rows_floats(s, out.w));
    if (fit >= 1) {
      stem_rows_conv(s, packed, bias, in, out, scratch, int(std::min<int64_t>(threads, fit)));
      return;
    }
  }
  if (scheme != BlockedScheme::ChannelTiles && one_channel_supports(s)) {
    one_channel_conv(s, g, packed, bias, in, out, scratch, threads);
    return;
  }
  if (scheme == BlockedScheme::Auto && row_tiles_supported(s, out.w)) scheme = BlockedScheme::RowTiles;
  if (scheme == BlockedScheme::RowTiles) {
    if (row_tiles_supported(s, out.w)) {
      row_tile_conv(s, g, packed, bias, in, out, scratch, threads);
      return;
    }
    scheme = BlockedScheme::PixelTiles;
  }
  if (scheme == BlockedScheme::Auto)
    scheme = channel_tile_preferred(s, out.h, out.w) ? BlockedScheme::ChannelTiles : BlockedScheme::PixelTiles;
  if (scheme == BlockedScheme::ChannelTiles && channel_tile_supports(s) && out.w >= kCols8)
    channel_tile_conv(s, packed + pixel_tile_floats(s), bias, in, out, scratch, threads);
  else
    pixel_tile_conv(s, g, packed, bias, in, out, scratch, threads);
}

// Depthwise (groups == in_c == out_c): each thread builds a channel's planes and convolves it
// right away while they are in L1/L2; a tile is V packets of pixels, one FMA per tap per packet.
// One depthwise tile of V packets: the taps are the loop-carried chain, so V independent
// accumulators (8 covers the FMA latency x ports) keep it throughput-bound.
template <int V>
inline void depthwise_tile(const float* src, const int64_t* tap_off, int taps, const float* w, float b,
                           Act act, float* dst) {
  using namespace Eigen::internal;
  Packet acc[V];
  for (int v = 0; v < V; ++v) acc[v] = pset1<Packet>(b);
  for (int t = 0; t < taps; ++t) {
    const Packet wv = pset1<Packet>(w[t]);
    const float* p = src + tap_off[t];
    for (int v = 0; v < V; ++v) acc[v] = pmadd(wv, ploadu<Packet>(p + v * kP), acc[v]);
  }
  for (int v = 0; v < V; ++v) pstoreu(dst + v * kP, kern::act_packet(act, acc[v]));
}

// Tiles of kDwV packets, the ragged end packet by packet (reads stay inside the plane's slack,
// which covers whole packets past n_flat).
constexpr int kDwV = 8;

void depthwise_channel(const Conv2d::Spec& s, const Geometry& g, const float* planes,
                       const int64_t* tap_off, const float* w, float b, CHW out, int c) {
  const int ow = out.w, tile = kDwV * kP;
  float* op = out.channel(c);
  alignas(64) float buf[kDwV * kP + 8];  // + 8: copy_floats' 8-float chunks stay inside
  for (int p0 = 0; p0 < g.n_flat; p0 += tile) {
    const int p1 = std::min(p0 + tile, g.n_flat);
    if (p1 - p0 == tile) {
      depthwise_tile<kDwV>(planes + p0, tap_off, g.taps, w, b, s.act, buf);
    } else {
      for (int p = p0; p < p1; p += kP)
        depthwise_tile<1>(planes + p, tap_off, g.taps, w, b, s.act, buf + (p - p0));
    }
    scatter_flat(buf, p0, p1, g.Wq, ow, op);
  }
}

namespace {

// Stride-1, zero-padded depthwise, kDwRows output rows at a time from a ring of padded input
// rows: no padded planes are built (on BiFPN's 64ch @48x64 building them cost as much as the
// convolution), and each input packet loaded serves every output row of the group it reaches
// (up to kh FMAs per load instead of one). Each output value still sums its taps in (ky, kx)
// order from the bias, as the one-row form did.
constexpr int kDwRows = 4;

// Output rows r < R of the group x V packets of output columns starting at x[0..V) (the last may
// overlap the one before: same values). lines[j] is the j-th input row the group reads (in
// ascending order); tap[j][r] the kernel row by which it reaches output row r, or -1.
template <int R, int V>
inline void dw_rows_tile(const float* const* lines, int nlines, const int (*tap)[kDwRows], int kw, int dil,
                         const float* w, float b, const int* x, float* const* dst) {
  using namespace Eigen::internal;
  Packet acc[R][V];
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v) acc[r][v] = pset1<Packet>(b);
  for (int j = 0; j < nlines; ++j)
    for (int kx = 0; kx < kw; ++kx) {
      Packet p[V];
      const float* src = lines[j] + kx * dil;
      for (int v = 0; v < V; ++v) p[v] = ploadu<Packet>(src + x[v]);
      for (int r = 0; r < R; ++r) {
        const int ky = tap[j][r];
        if (ky < 0) continue;
        const Packet wv = pset1<Packet>(w[ky * kw + kx]);
        for (int v = 0; v < V; ++v) acc[r][v] = pmadd(wv, p[v], acc[r][v]);
      }
    }
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v) pstoreu(dst[r] + x[v], acc[r][v]);
}

// Packets of columns per tile: R x kDwV accumulators stay within the register file (32 vector
// registers with AVX-512, 16 with AVX2 / SSE).
constexpr int kDwV = kP >= 16 ? 4 : 2;

// One group of R output rows over the whole row width: tiles of kDwV packets, then the last
// 1-kDwV with the final one ending at ow; a row narrower than a packet goes through tmp.
template <int R>
void dw_rows(const float* const* lines, int nlines, const int (*tap)[kDwRows], int kw, int dil,
             const float* w, float b, int ow, float* const* dst) {
  kern::for_each_row_tile<R, kDwV, kP>(ow, dst, [&](auto packets, const int* xs, float* const* d) {
    dw_rows_tile<R, decltype(packets)::value>(lines, nlines, tap, kw, dil, w, b, xs, d);
  });
}

// Padded input rows live in a small ring on the stack (one copy per input row, in L1), so the
// border columns run the same vector code as the interior.
constexpr int kDwRingFloats = 16384;
constexpr int kDwMaxLines = 64;  // input rows one group reads: (kh - 1) * dilation + kDwRows

int dw_ring_lines(const Conv2d::Spec& s) { return (s.kh - 1) * s.dilation + kDwRows; }
int dw_line_floats(const Conv2d::Spec& s, int W) { return (W + 2 * s.pad + kP + 15) / 16 * 16; }
bool dw_direct_supports(const Conv2d::Spec& s, int W) {
  return s.stride == 1 && s.pad_mode == PadMode::Zero && dw_ring_lines(s) <= kDwMaxLines &&
         int64_t(dw_ring_lines(s)) * dw_line_floats(s, W) <= kDwRingFloats;
}

void depthwise_direct_channel(const Conv2d::Spec& s, const float* w, float b, ConstCHW in, CHW out,
                              int c) {
  const int H = in.h, W = in.w, ow = out.w, pad = s.pad, dil = s.dilation, kw = s.kw;
  const int R = dw_ring_lines(s), L = dw_line_floats(s, W);
  alignas(64) float ring[kDwRingFloats];
  const float* ip = in.channel(c);
  float* op = out.channel(c);
  // Zero the pad columns and slack once; the copies below only overwrite [pad, pad + W).
  for (int r = 0; r < R; ++r) std::memset(ring + r * L, 0, sizeof(float) * size_t(L));
  int next_row = 0;  // next input row to copy into the ring
  const float* lines[kDwMaxLines];
  int tap[kDwMaxLines][kDwRows];
  for (int oy0 = 0; oy0 < out.h; oy0 += kDwRows) {
    const int rows = std::min(kDwRows, out.h - oy0);
    // Input rows the group reads, inside the image (zero padding: the others add nothing).
    const int lo = std::max(0, oy0 - pad), hi = std::min(H - 1, oy0 + rows - 1 - pad + (s.kh - 1) * dil);
    for (; next_row <= hi; ++next_row) kern::copy_floats(ring + (next_row % R) * L + pad, ip + int64_t(next_row) * W, W);
    int nlines = 0;
    for (int iy = lo; iy <= hi; ++iy, ++nlines) {
      lines[nlines] = ring + (iy % R) * L;
      for (int r = 0; r < kDwRows; ++r) {
        const int d = iy - (oy0 + r - pad);  // = ky * dil when row r reads iy
        const bool hit = r < rows && d >= 0 && d < s.kh * dil && (dil == 1 || d % dil == 0);
        tap[nlines][r] = hit ? (dil == 1 ? d : d / dil) : -1;
      }
    }
    float* dst[kDwRows];
    for (int r = 0; r < rows; ++r) dst[r] = op + int64_t(oy0 + r) * ow;
    switch (rows) {
      case 1: dw_rows<1>(lines, nlines, tap, kw, dil, w, b, ow, dst); break;
      case 2: dw_rows<2>(lines, nlines, tap, kw, dil, w, b, ow, dst); break;
      case 3: dw_rows<3>(lines, nlines, tap, kw, dil, w, b, ow, dst); break;
      default: dw_rows<4>(lines, nlines, tap, kw, dil, w, b, ow, dst); break;
    }
    if (s.act != Act::None)
      for (int r = 0; r < rows; ++r) kern::bias_act_span(s.act, 0.f, dst[r], ow);
  }
}

}  // namespace

void depthwise_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                    CHW out, float* scratch, int threads) {
  const bool par = threads > 1 && in.numel() >= (1 << 13);
  if (dw_direct_supports(s, in.w) && s.kh <= kMaxTapOffsets) {
    kern::parallel_for(par ? threads : 1, s.in_c, [&](int64_t c) {
      depthwise_direct_channel(s, weight + c * s.kh * s.kw, bias[c], in, out, int(c));
    });
    return;
  }
  const Geometry g = geometry(s, in.h, in.w, out.h, out.w);
  if (g.taps > kMaxTapOffsets) return;  // excluded by blocked_supports
  int64_t tap_off[kMaxTapOffsets];
  tap_offsets(s, g, 1, tap_off);  // one channel's taps
  const int64_t ch_stride = int64_t(g.s) * g.s * g.plane;
  kern::parallel_for(par ? threads : 1, s.in_c, [&](int64_t c64) {
    const int c = int(c64);
    build_planes(s, g, in, scratch, c, c + 1);
    const float* planes = scratch + c * ch_stride;
    const float* w = weight + int64_t(c) * g.taps;
    const float b = bias[c];
    depthwise_channel(s, g, planes, tap_off, w, b, out, c);
  });
}

}  // namespace conv_impl
}  // namespace mmism
