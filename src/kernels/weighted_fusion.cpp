// Weighted fusion, see weighted_fusion.h. One channel at a time, on whole planes: the first
// input writes the plane, the others add to it, so every value sees w_0 * a_0 + w_1 * a_1 + ...
// in input order (products rounded, then sums: the code is compiled without contraction), and
// the loops run over whole planes or rows instead of one short row at a time.
#include "src/kernels/weighted_fusion.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "src/kernels/act_packet.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

// dst[i] (=|+=) w * src[i] for i < n.
void axpy(float* __restrict dst, const float* __restrict src, float w, int64_t n, bool first) {
  if (first)
    for (int64_t i = 0; i < n; ++i) dst[i] = w * src[i];
  else
    for (int64_t i = 0; i < n; ++i) dst[i] += w * src[i];
}

// Nearest x2: source row y feeds output rows 2y and 2y + 1, source column x output columns 2x
// and 2x + 1; the product w * src is the same value for all four.
void add_up2(float* __restrict dst, const float* __restrict src, float w, int h, int wd, bool first,
             float* __restrict prod) {
  const int W = 2 * wd;
  for (int y = 0; y < h; ++y) {
    const float* s = src + int64_t(y) * wd;
    for (int x = 0; x < wd; ++x) prod[x] = w * s[x];
    for (int r = 0; r < 2; ++r) {
      float* d = dst + int64_t(2 * y + r) * W;
      if (first) {
        for (int x = 0; x < wd; ++x) d[2 * x] = d[2 * x + 1] = prod[x];
      } else {
        for (int x = 0; x < wd; ++x) {
          d[2 * x] += prod[x];
          d[2 * x + 1] += prod[x];
        }
      }
    }
  }
}

// Max-pool 3x3 / 2 / pad 1 of a 2H x 2W plane: output (y, x) is the max over rows 2y-1 .. 2y+1
// and columns 2x-1 .. 2x+1. Only row / column -1 is ever out of range, and a padded cell never
// wins, so reading row (column) 0 in its place leaves the max unchanged. The max of the three
// rows is taken first (contiguous), then of three columns.
void add_maxpool(float* __restrict dst, const float* __restrict src, float w, int H, int W, bool first,
                 float* __restrict vmax) {
  const int sw = 2 * W;
  for (int y = 0; y < H; ++y) {
    const float* r1 = src + int64_t(2 * y) * sw;
    const float* r0 = y > 0 ? r1 - sw : r1;
    const float* r2 = r1 + sw;
    for (int j = 0; j < sw; ++j) vmax[j] = std::max(std::max(r0[j], r1[j]), r2[j]);
    float* d = dst + int64_t(y) * W;
    const float m0 = std::max(vmax[0], vmax[1]);
    d[0] = first ? w * m0 : d[0] + w * m0;
    for (int x = 1; x < W; ++x) {
      const float m = std::max(std::max(vmax[2 * x - 1], vmax[2 * x]), vmax[2 * x + 1]);
      if (first)
        d[x] = w * m;
      else
        d[x] += w * m;
    }
  }
}

constexpr int kMaxRow = 8192;  // row scratch on the stack: twice the widest output row

}  // namespace

void weighted_fusion(const FusionInput* in, int n, CHW out, Act act, int threads) {
  const int H = out.h, W = out.w;
  if (n < 1 || 2 * W > kMaxRow) throw std::invalid_argument("weighted_fusion: no inputs or rows too wide");
  for (int i = 0; i < n; ++i) {
    const ConstCHW& x = in[i].x;
    const bool ok = in[i].how == Resample::Same         ? (x.h == H && x.w == W)
                    : in[i].how == Resample::NearestUp2 ? (2 * x.h == H && 2 * x.w == W)
                                                        : (x.h == 2 * H && x.w == 2 * W);
    if (!ok || x.c != out.c || !x.data)
      throw std::invalid_argument("weighted_fusion: input " + std::to_string(i) + " is " + std::to_string(x.c) +
                                  "x" + std::to_string(x.h) + "x" + std::to_string(x.w) + " for an output of " +
                                  std::to_string(out.c) + "x" + std::to_string(H) + "x" + std::to_string(W));
  }
  const int64_t plane = int64_t(H) * W;
  kern::parallel_for(threads, out.c, [&](int64_t c) {
    float row[kMaxRow];
    float* d = out.channel(c);
    for (int i = 0; i < n; ++i) {
      const float* s = in[i].x.channel(c);
      const float w = in[i].weight;
      switch (in[i].how) {
        case Resample::Same: axpy(d, s, w, plane, i == 0); break;
        case Resample::NearestUp2: add_up2(d, s, w, H / 2, W / 2, i == 0, row); break;
        case Resample::MaxPool3s2: add_maxpool(d, s, w, H, W, i == 0, row); break;
      }
    }
    if (act != Act::None) kern::bias_act_span(act, 0.f, d, plane);
  });
}

}  // namespace mmism
