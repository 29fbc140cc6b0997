// The stem conv (RegNet's 3 -> 32, 3x3 stride 2 at 192x256) by output rows. A 3-channel
// reduction is short (27 steps), so the blocked path's fixed costs per tile dominated it: the
// channel tiles spent a third of their time in the packet transpose that scatters pixel-major
// tiles into the planes, the pixel tiles in copying their tile buffer out. Here each output row
// reads its 3 padded input rows per channel from a small per-thread ring, split once into even
// and odd columns (so every tap of a packet of 16 output pixels is one contiguous load), and
// the register tile (8 output channels x up to 3 packets) is stored straight into the output
// rows. Every output sums from the bias in (ci, ky, kx) order with the same fused
// multiply-adds: bit for bit the blocked path's result.
#include <algorithm>
#include <cstring>
#include <type_traits>

#include "src/kernels/act_packet.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/row_tiles.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace conv_impl {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kOcb = 8;         // output channels per register tile
constexpr int kV = 3;           // packets of output pixels per register tile
constexpr int kMaxInC = 4;      // input channels this kernel takes
constexpr int kRing = 3;        // padded input rows one output row reads
constexpr int kMaxSteps = kMaxInC * 9;

constexpr int kReadAheadRows = 4;  // two output rows ahead
constexpr int kLine = 16;          // floats per 64-byte cache line

// Floats of one phase of one ring line: output columns 0 .. ow, the last one read by kx = 2.
int64_t phase_floats(int ow) { return (int64_t(ow) + 1 + 15) / 16 * 16; }

// Padded row p (input row p - 1, zero outside the image) of channel `ip`, split into even padded
// columns (ev[j] = padded[2j] = input column 2j - 1) and odd ones (od[j] = input column 2j).
void fill_phases(const float* ip, int H, int W, int p, int ow, float* ev, float* od) {
  const int y = p - 1;
  if (y < 0 || y >= H) {
    std::memset(ev, 0, sizeof(float) * size_t(ow + 1));
    std::memset(od, 0, sizeof(float) * size_t(ow + 1));
    return;
  }
  const float* r = ip + int64_t(y) * W;
  // The input (the frame's RGB, evicted by its weights) comes from memory: request the row
  // kReadAheadRows further down now, rather than stall on it later.
  if (y + kReadAheadRows < H)
    for (int j = 0; j < W; j += kLine) __builtin_prefetch(r + int64_t(kReadAheadRows) * W + j, 0, 3);
  ev[0] = 0.f;
  const int ne = std::min(ow + 1, (W + 2) / 2);  // even j with 2j - 1 < W
  for (int j = 1; j < ne; ++j) ev[j] = r[2 * j - 1];
  for (int j = std::max(ne, 1); j <= ow; ++j) ev[j] = 0.f;
  const int no = std::min(ow + 1, (W + 1) / 2);  // odd j with 2j < W
  for (int j = 0; j < no; ++j) od[j] = r[2 * j];
  for (int j = no; j <= ow; ++j) od[j] = 0.f;
}

// 8 output channels x V packets at columns xs[0..V) of one output row: src[st] is the first
// output column's input for step st = (ci, ky, kx); w the block's weights (8 per step, wstep
// apart). The activation is a template argument (kern::with_act) and the step loop runs at
// least once (steps = 9 x input channels), so the accumulators stay in registers.
template <int V, Act A>
__attribute__((noinline)) void stem_tile_act(const float* const* src, int steps, const float* w, int64_t wstep,
                                             const float* bias8, const int* xs, float* const* dst) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(bias8[o]);
  int st = 0;
  do {
    Packet x[V];
    for (int v = 0; v < V; ++v) x[v] = ploadu<Packet>(src[st] + xs[v]);
    for (int o = 0; o < kOcb; ++o) {
      const Packet wv = pset1<Packet>(w[o]);
      for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, x[v], acc[o][v]);
    }
    w += wstep;
  } while (++st < steps);
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(dst[o] + xs[v], kern::act_packet(A, acc[o][v]));
}
template <int V>
void stem_tile(const float* const* src, int steps, const float* w, int64_t wstep, const float* bias8, Act act,
               const int* xs, float* const* dst) {
  kern::with_act(act, [&](auto a) { stem_tile_act<V, decltype(a)::value>(src, steps, w, wstep, bias8, xs, dst); });
}

}  // namespace

bool stem_rows_supports(const Conv2d::Spec& s, int out_w) {
  return s.groups == 1 && s.in_c <= kMaxInC && s.kh == 3 && s.kw == 3 && s.stride == 2 && s.pad == 1 &&
         s.dilation == 1 && s.pad_mode == PadMode::Zero && s.out_c % kOcb == 0 && out_w >= kP;
}

size_t stem_rows_floats(const Conv2d::Spec& s, int out_w) {
  return size_t(s.in_c) * kRing * 2 * size_t(phase_floats(out_w));
}

void stem_rows_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in, CHW out,
                    float* scratch, int threads) {
  const int H = in.h, W = in.w, oh = out.h, ow = out.w, cin = s.in_c, nob = s.out_c / kOcb;
  const int64_t L = phase_floats(ow);
  const size_t per = stem_rows_floats(s, ow);
  kern::parallel(threads > 1 && oh > 1 ? std::min(threads, oh) : 1, [&](int t, int nt) {
    float* ring = scratch + per * size_t(t);  // [ci][slot][even | odd][L]
    int held[kRing] = {-1, -1, -1};           // the padded row each slot holds
    const float* src[kMaxSteps];
    float* dst[kOcb];
    for (int oy = oh * t / nt; oy < oh * (t + 1) / nt; ++oy) {
      for (int ky = 0; ky < 3; ++ky) {
        const int p = 2 * oy + ky, slot = p % kRing;
        if (held[slot] != p) {
          for (int ci = 0; ci < cin; ++ci) {
            float* ev = ring + (int64_t(ci) * kRing + slot) * 2 * L;
            fill_phases(in.channel(ci), H, W, p, ow, ev, ev + L);
          }
          held[slot] = p;
        }
        for (int ci = 0; ci < cin; ++ci) {
          const float* ev = ring + (int64_t(ci) * kRing + slot) * 2 * L;
          const int st = (ci * 3 + ky) * 3;
          src[st] = ev;           // kx = 0: padded column 2 ox
          src[st + 1] = ev + L;   // kx = 1: 2 ox + 1
          src[st + 2] = ev + 1;   // kx = 2: 2 ox + 2
        }
      }
      for (int ob = 0; ob < nob; ++ob) {
        int64_t wstep;
        const float* w = pixel_tile_weights(s, packed, 0, ob, &wstep);
        const float* b8 = bias + ob * kOcb;
        for (int o = 0; o < kOcb; ++o) dst[o] = out.channel(ob * kOcb + o) + int64_t(oy) * ow;
        kern::for_each_row_tile<kOcb, kV, kP>(ow, dst, [&](auto packets, const int* xs, float* const* d) {
          stem_tile<decltype(packets)::value>(src, cin * 9, w, wstep, b8, s.act, xs, d);
        });
      }
    }
  });
}

}  // namespace conv_impl
}  // namespace mmism
