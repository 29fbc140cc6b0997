// A bottleneck block by bands of output rows, see bottleneck.h.
#include "src/kernels/bottleneck.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "src/kernels/act_packet.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/pointwise_kernel.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

constexpr int kBandRows = 3;  // output rows per band: one row block of the channel tiles

// One thread's buffers: f.a's output as zero-padded rows (f.b's planes), the f.a rows it computes
// before they are copied in, and the band's input to f.c.
struct Bands : BottleneckDims {
  int S = 1;        // f.b's stride
  int rows_in = 0;  // padded input rows a whole band reads
  int keep = 0;     // of them, the first rows of the next band
  int64_t band_plane = 0, a_plane = 0, c_plane = 0;

  Bands(const BottleneckConvs& blk, int in_h, int in_w) : BottleneckDims(blk, in_h, in_w) {
    S = blk.b->spec().stride;
    rows_in = (kBandRows - 1) * S + 3;
    keep = 3 - S;
    band_plane = plane(int64_t(rows_in) * wp);
    a_plane = plane(int64_t(rows_in) * W);
    c_plane = plane(int64_t(kBandRows) * ow);
  }
  size_t floats() const { return size_t(wb) * (band_plane + a_plane) + size_t(kc) * c_plane; }
};

// Bands [b0, b1) of the output on this thread, in order: each whole band's last `keep` padded
// rows are the next one's first, so f.a computes every row once (but at the range's start).
void run_bands(const BottleneckConvs& blk, const Bands& L, ConstCHW x, CHW out, float* buf, int b0, int b1) {
  const Conv2d &a = *blk.a, &b = *blk.b, &c = *blk.c;
  float* planes = buf;
  float* a_rows = planes + L.wb * L.band_plane;
  float* stacked = a_rows + L.wb * L.a_plane;
  // The pad columns stay zero: the rows below only ever write columns [1, W + 1).
  std::memset(planes, 0, sizeof(float) * size_t(L.wb * L.band_plane));
  for (int band = b0; band < b1; ++band) {
    const int oy0 = band * kBandRows, rows = std::min(kBandRows, L.oh - oy0);
    const int p0 = oy0 * L.S, n_in = (rows - 1) * L.S + 3;  // padded rows [p0, p0 + n_in)
    int j0 = 0;
    if (band > b0) {
      for (int ch = 0; ch < L.wb; ++ch) {
        float* pc = planes + ch * L.band_plane;
        std::memcpy(pc, pc + int64_t(L.rows_in - L.keep) * L.wp, sizeof(float) * size_t(L.keep) * L.wp);
      }
      j0 = L.keep;
    }
    // Padded row p0 + j is input row p0 + j - 1; those outside the image are zero.
    const int ya = std::max(0, p0 + j0 - 1), yb = std::min(L.H, p0 + n_in - 1);
    for (int j = j0; j < n_in; ++j) {
      const int y = p0 + j - 1;
      if (y >= 0 && y < L.H) continue;
      for (int ch = 0; ch < L.wb; ++ch)
        std::memset(planes + ch * L.band_plane + int64_t(j) * L.wp + 1, 0, sizeof(float) * size_t(L.W));
    }
    if (yb > ya) {
      pointwise::run_columns(a.packed_weight(), a.folded_bias(), L.wb, L.cin, x.data + int64_t(ya) * L.W,
                             x.plane(), a_rows, L.a_plane, 0, int64_t(yb - ya) * L.W, a.spec().act);
      for (int ch = 0; ch < L.wb; ++ch)
        for (int y = ya; y < yb; ++y)
          kern::copy_floats(planes + ch * L.band_plane + int64_t(y + 1 - p0) * L.wp + 1,
                            a_rows + ch * L.a_plane + int64_t(y - ya) * L.W, L.W);
    }
    conv_impl::channel_tile_rows(b.spec(), b.packed_weight(), b.folded_bias(), planes, L.wp, L.band_plane,
                                 stacked, L.c_plane, rows, L.ow, 0, b.spec().groups);
    if (blk.proj) {  // the strided block input under f.b's output, as subsample() makes it
      for (int ch = 0; ch < L.cin; ++ch)
        for (int r = 0; r < rows; ++r) {
          const float* src = x.channel(ch) + int64_t(oy0 + r) * L.S * L.W;
          float* dst = stacked + (L.wb + ch) * L.c_plane + r * L.ow;
          if (L.S == 2) {  // constant stride: vectorises
            for (int j = 0; j < L.ow; ++j) dst[j] = src[2 * j];
          } else {
            for (int j = 0; j < L.ow; ++j) dst[j] = src[j];
          }
        }
    }
    const int64_t o0 = int64_t(oy0) * L.ow;
    pointwise::run_columns(c.packed_weight(), c.folded_bias(), c.spec().out_c, L.kc, stacked, L.c_plane,
                           out.data + o0, out.plane(), 0, int64_t(rows) * L.ow, c.spec().act,
                           blk.proj ? nullptr : x.data + o0, x.plane());
  }
}

}  // namespace

size_t bottleneck_rows_thread_floats(const BottleneckConvs& blk, int in_h, int in_w) {
  return Bands(blk, in_h, in_w).floats();
}

void bottleneck_rows(const BottleneckConvs& blk, ConstCHW x, CHW out, float* scratch,
                     size_t scratch_floats, int threads, size_t thread_stride) {
  bottleneck_check(blk, x, out, "bottleneck_rows");
  const Bands L(blk, x.h, x.w);
  if (L.W < kern::kPacket || L.ow < kern::kPacket)
    throw std::invalid_argument("bottleneck_rows: rows narrower than a packet");
  const size_t need = L.floats();
  if (thread_stride != 0 && (thread_stride < need || thread_stride % 16 != 0))
    throw std::invalid_argument("bottleneck_rows: thread_stride below the buffer or not a multiple of 16");
  const size_t per = thread_stride != 0 ? thread_stride : need;
  if (!scratch || scratch_floats < need) throw std::invalid_argument("bottleneck_rows: scratch too small");
  const int bands = (L.oh + kBandRows - 1) / kBandRows;
  const int64_t fit = int64_t((scratch_floats - need) / per + 1);  // threads whose buffers fit
  const int nt = int(std::min<int64_t>({int64_t(kern::team(threads)), bands, fit}));
  kern::parallel(nt, [&](int t, int n) {
    run_bands(blk, L, x, out, scratch + per * size_t(t), int(int64_t(bands) * t / n),
              int(int64_t(bands) * (t + 1) / n));
  });
}

}  // namespace mmism
