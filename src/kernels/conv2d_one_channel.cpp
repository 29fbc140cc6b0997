// The one-output-channel 3x3 conv (Monodepth2's disparity conv, 16 -> 1 at 192x256) by blocks
// of output rows. The flat one-channel tiles of conv2d_blocked.cpp load one input packet per FMA
// (40 GFLOP/s) and first build padded planes of the whole input (3.2 MB); here kRows output rows
// are computed together from a ring of padded input rows per channel, so each packet loaded
// serves up to 3 output rows, and only kRows new rows per channel are padded per block. Every
// output still sums from the bias in (ci, ky, kx) order with the same fused multiply-adds,
// including those on zero-padding rows: bit for bit the flat tiles' result.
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
constexpr int kRows = 4;                   // output rows per block
constexpr int kLines = kRows + 2;          // input rows one block reads (3x3 only)
constexpr int kV = kP >= 16 ? 4 : 2;       // packets of columns per tile: kRows x kV accumulators
constexpr int kWeightStep = 8;             // the pixel-tile packing: 8 output channels per (ci, tap)

inline int reflect_row(int i, int n) {  // ReflectionPad2d: edge not repeated
  if (i < 0) i = -i;
  if (i >= n) i = 2 * (n - 1) - i;
  return i;
}

int lines_per_block(const Conv2d::Spec& s) { return kRows + s.kh - 1; }
int line_floats(const Conv2d::Spec& s, int W) { return (W + 2 * s.pad + kP + 15) / 16 * 16; }
int64_t ring_floats(const Conv2d::Spec& s, int W) { return int64_t(s.in_c) * lines_per_block(s) * line_floats(s, W); }

// line = padded input row yp (of H + 2 pad rows) of one channel: pad cells of zero or reflection
// on both sides, zero slack after.
void fill_line(const Conv2d::Spec& s, const float* ip, int H, int W, int yp, float* line, int L) {
  const int pad = s.pad, Wp = W + 2 * pad, y = yp - pad;
  const bool reflect = s.pad_mode == PadMode::Reflect;
  if (!reflect && (y < 0 || y >= H)) {
    std::memset(line, 0, sizeof(float) * size_t(L));
    return;
  }
  const float* row = ip + int64_t(reflect_row(y, H)) * W;
  for (int j = 0; j < pad; ++j) {
    line[j] = reflect ? row[reflect_row(j - pad, W)] : 0.f;
    line[pad + W + j] = reflect ? row[reflect_row(W + j, W)] : 0.f;
  }
  std::memcpy(line + pad, row, sizeof(float) * size_t(W));
  std::memset(line + Wp, 0, sizeof(float) * size_t(L - Wp));
}

// Rows r < R of the block x V packets of columns starting at x[0..V). The block reads R + 2
// padded input rows per channel: row j of channel ci at ring + ci * ch_stride + slot[j]; output
// row r reads rows r + ky. The 3x3 taps are compile-time, so the loops unroll completely and
// the accumulators stay in registers (noinline: as in the blocked tiles, inlined they spilled).
template <int R, int V>
__attribute__((noinline)) void rows_tile(const float* ring, int64_t ch_stride, const int64_t* slot, int in_c,
                                         const float* w, float b, Act act, const int* x, float* const* dst) {
  using namespace Eigen::internal;
  Packet acc[R][V];
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v) acc[r][v] = pset1<Packet>(b);
  for (int ci = 0; ci < in_c; ++ci) {
    const float* wc = w + int64_t(ci) * 9 * kWeightStep;
    const float* rc = ring + ci * ch_stride;
#pragma GCC unroll 8
    for (int j = 0; j < R + 2; ++j)
#pragma GCC unroll 3
      for (int kx = 0; kx < 3; ++kx) {
        Packet p[V];
        const float* src = rc + slot[j] + kx;
        for (int v = 0; v < V; ++v) p[v] = ploadu<Packet>(src + x[v]);
#pragma GCC unroll 4
        for (int r = 0; r < R; ++r) {
          const int ky = j - r;
          if (ky < 0 || ky >= 3) continue;
          const Packet wv = pset1<Packet>(wc[(ky * 3 + kx) * kWeightStep]);
          for (int v = 0; v < V; ++v) acc[r][v] = pmadd(wv, p[v], acc[r][v]);
        }
      }
  }
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < V; ++v) pstoreu(dst[r] + x[v], kern::act_packet(act, acc[r][v]));
}

// One block of R output rows over the whole width: tiles of kV packets, then the last 1..kV with
// the final one ending at ow (overlapping: the same values again); a row narrower than a
// packet goes through tmp (the lines' slack covers the reads).
template <int R>
void rows_block(const float* ring, int64_t ch_stride, const int64_t* slot, const Conv2d::Spec& s,
                const float* w, float b, int ow, float* const* dst) {
  kern::for_each_row_tile<R, kV, kP>(ow, dst, [&](auto packets, const int* xs, float* const* d) {
    rows_tile<R, decltype(packets)::value>(ring, ch_stride, slot, s.in_c, w, b, s.act, xs, d);
  });
}

}  // namespace

bool one_channel_rows_supports(const Conv2d::Spec& s) {
  return s.out_c == 1 && s.groups == 1 && s.stride == 1 && s.dilation == 1 && s.kh == 3 && s.kw == 3;
}

size_t one_channel_rows_floats(const Conv2d::Spec& s, int in_w) { return size_t(ring_floats(s, in_w)); }

void one_channel_rows_conv(const Conv2d::Spec& s, const float* packed, const float* bias, ConstCHW in,
                           CHW out, float* scratch, int threads) {
  const int H = in.h, W = in.w, oh = out.h, ow = out.w;
  const int nl = lines_per_block(s), L = line_floats(s, W);
  const int blocks = (oh + kRows - 1) / kRows;
  kern::parallel(std::max(1, std::min(threads, blocks)), [&](int t, int nt) {
    // The ring: line of padded row yp of channel ci at ring + (ci * nl + yp % nl) * L.
    float* ring = scratch + int64_t(t) * ring_floats(s, W);
    int next = 0;  // the next padded row to fill (the rows before it are in the ring)
    const int b0 = blocks * t / nt, b1 = blocks * (t + 1) / nt;
    for (int blk = b0; blk < b1; ++blk) {
      const int oy0 = blk * kRows, rows = std::min(kRows, oh - oy0);
      const int nread = rows + s.kh - 1;  // padded rows oy0 .. oy0 + nread - 1
      next = std::max(next, oy0);
      for (; next < oy0 + nread; ++next)
        for (int ci = 0; ci < s.in_c; ++ci)
          fill_line(s, in.channel(ci), H, W, next, ring + (int64_t(ci) * nl + next % nl) * L, L);
      int64_t slot[kLines];
      for (int j = 0; j < nread; ++j) slot[j] = int64_t((oy0 + j) % nl) * L;
      float* dst[kRows];
      for (int r = 0; r < rows; ++r) dst[r] = out.data + int64_t(oy0 + r) * ow;
      const int64_t cs = int64_t(nl) * L;
      const float b = bias[0];
      switch (rows) {
        case 1: rows_block<1>(ring, cs, slot, s, packed, b, ow, dst); break;
        case 2: rows_block<2>(ring, cs, slot, s, packed, b, ow, dst); break;
        case 3: rows_block<3>(ring, cs, slot, s, packed, b, ow, dst); break;
        default: rows_block<kRows>(ring, cs, slot, s, packed, b, ow, dst); break;
      }
    }
  });
}

}  // namespace conv_impl
}  // namespace mmism
