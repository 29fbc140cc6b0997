// Resizing with F.interpolate's index arithmetic (float scales computed from the sizes, as torch
// does when it is given an output size). Source indices and weights are computed per row and
// per column once, then every channel reuses them.
#include "src/kernels/resize.h"
#include "src/runtime/parallel.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace mmism {
namespace {

void check(ConstCHW in, CHW out, const char* what) {
  if (in.c != out.c || in.h <= 0 || in.w <= 0 || out.h <= 0 || out.w <= 0)
    throw std::invalid_argument(std::string(what) + ": bad sizes " + std::to_string(in.c) + "x" +
                                std::to_string(in.h) + "x" + std::to_string(in.w) + " -> " +
                                std::to_string(out.c) + "x" + std::to_string(out.h) + "x" +
                                std::to_string(out.w));
  if (in.data == out.data) throw std::invalid_argument(std::string(what) + ": output aliases input");
}

// torch nearest_idx: src = min(floor(dst * (in/out)), in - 1), scale in float.
inline int nearest_src(int dst, int in, int out) {
  if (in == out) return dst;
  if (out == 2 * in) return dst >> 1;
  const float scale = float(in) / float(out);
  return std::min(int(std::floor(float(dst) * scale)), in - 1);
}

// One axis of bilinear interpolation: src index pair and weight of the second.
struct Tap {
  int i0, i1;
  float l1;
};
inline Tap bilinear_tap(int dst, int in, int out, bool align_corners) {
  float src;
  if (align_corners) {
    const float scale = out > 1 ? float(in - 1) / float(out - 1) : 0.f;
    src = scale * float(dst);
  } else {
    const float scale = float(in) / float(out);
    src = scale * (float(dst) + 0.5f) - 0.5f;
    if (src < 0.f) src = 0.f;
  }
  int i0 = int(src);  // src >= 0, so truncation is floor
  if (i0 > in - 1) i0 = in - 1;
  const int i1 = i0 + (i0 < in - 1 ? 1 : 0);
  float l1 = src - float(i0);
  if (l1 < 0.f) l1 = 0.f;
  return {i0, i1, l1};
}

// Per-row/per-column taps live on the stack for typical sizes; bigger maps use a fallback path.
constexpr int kMaxTaps = 4096;

// Two horizontally blended source rows (tx applied), tagged with their source row: output rows
// that share a source row reuse its blend.
class BlendedRows {
 public:
  BlendedRows(const float* plane, int W, const Tap* tx, int ow) : plane_(plane), W_(W), tx_(tx), ow_(ow) {}
  // The blend of source row i: wx0 * row[i0] + wx1 * row[i1] per output column (torch's inner
  // term). Rows are asked for in non-decreasing order, two at a time (i0 then i1 <= i0 + 1), so
  // the slot with the smaller row is never needed again.
  const float* row(int i) {
    for (int k = 0; k < 2; ++k)
      if (tag_[k] == i) return buf_[k];
    const int k = tag_[0] <= tag_[1] ? 0 : 1;
    const float* r = plane_ + size_t(i) * W_;
    float* h = buf_[k];
    for (int x = 0; x < ow_; ++x) {
      const Tap& t = tx_[x];
      const float wx1 = t.l1, wx0 = 1.f - wx1;
      h[x] = wx0 * r[t.i0] + wx1 * r[t.i1];
    }
    tag_[k] = i;
    return h;
  }

 private:
  const float* plane_;
  int W_;
  const Tap* tx_;
  int ow_;
  int tag_[2] = {-1, -1};
  float buf_[2][kMaxTaps];
};

// Separable: each source row is blended along W once, then every output row is a blend of two
// blended rows along H, contiguous and vectorised. The arithmetic per output value is torch's
// (and the plain 2D loop's): wy0 * (wx0 * a + wx1 * b) + wy1 * (wx0 * c + wx1 * d).
template <bool Accumulate>
void bilinear(ConstCHW in, CHW out, bool align_corners, int threads) {
  if (out.h > kMaxTaps || out.w > kMaxTaps)
    throw std::invalid_argument("resize_bilinear: output larger than " + std::to_string(kMaxTaps));
  Tap ty[kMaxTaps], tx[kMaxTaps];
  for (int y = 0; y < out.h; ++y) ty[y] = bilinear_tap(y, in.h, out.h, align_corners);
  for (int x = 0; x < out.w; ++x) tx[x] = bilinear_tap(x, in.w, out.w, align_corners);
  const int W = in.w, ow = out.w;
  kern::parallel_for(out.numel() >= kern::kParallelMinElems ? threads : 1, in.c, [&](int64_t c) {
    BlendedRows rows(in.channel(c), W, tx, ow);
    float* op = out.channel(c);
    for (int y = 0; y < out.h; ++y) {
      const float* h0 = rows.row(ty[y].i0);
      const float* h1 = rows.row(ty[y].i1);
      const float wy1 = ty[y].l1, wy0 = 1.f - wy1;
      float* o = op + size_t(y) * ow;
      for (int x = 0; x < ow; ++x) {
        const float v = wy0 * h0[x] + wy1 * h1[x];
        if (Accumulate)
          o[x] += v;
        else
          o[x] = v;
      }
    }
  });
}

}  // namespace

void resize_nearest(ConstCHW in, CHW out, int threads) {
  check(in, out, "resize_nearest");
  if (out.w > kMaxTaps)
    throw std::invalid_argument("resize_nearest: output wider than " + std::to_string(kMaxTaps));
  int sx[kMaxTaps];
  for (int x = 0; x < out.w; ++x) sx[x] = nearest_src(x, in.w, out.w);
  const int W = in.w, ow = out.w;
  kern::parallel_for(out.numel() >= kern::kParallelMinElems ? threads : 1, in.c, [&](int64_t c) {
    const float* ip = in.channel(c);
    float* op = out.channel(c);
    for (int y = 0; y < out.h; ++y) {
      const float* r = ip + size_t(nearest_src(y, in.h, out.h)) * W;
      float* o = op + size_t(y) * ow;
      for (int x = 0; x < ow; ++x) o[x] = r[sx[x]];
    }
  });
}

void resize_bilinear(ConstCHW in, CHW out, bool align_corners, int threads) {
  check(in, out, "resize_bilinear");
  bilinear<false>(in, out, align_corners, threads);
}

void add_resize_bilinear(ConstCHW in, CHW out, int threads) {
  check(in, out, "add_resize_bilinear");
  bilinear<true>(in, out, false, threads);
}

}  // namespace mmism
