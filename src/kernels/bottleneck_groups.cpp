// A bottleneck block split over f.b's groups, see bottleneck.h.
#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "src/kernels/act_packet.h"
#include "src/kernels/bottleneck.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/pointwise_kernel.h"
#include "src/kernels/shifted_planes.h"
#include "src/kernels/subsample.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

// Shifted planes from this many pixels up (stride 1): measured in the trunk (BM_RegNetStages),
// stage 3's 12x16 blocks run 6-10 % faster at 1 and 2 threads; on stage 4's 6x8 the three
// plane copies cost what the tiles save (no gain at 1 thread, slower at 2).
constexpr int64_t kShiftedMinPixels = 192;

// The team's buffers, in the scratch: f.b's input planes, then f.c's input. Stride 1: f.a writes
// into shifted planes (src/kernels/shifted_planes.h); stride 2 (a stage's first block): f.a's
// output, then the same as zero-padded planes for the channel tiles.
struct Groups : BottleneckDims {
  int groups = 1, cg = 0;  // f.b's groups and channels per group
  bool shifted = false;
  int64_t a_plane = 0, pad_plane = 0, c_plane = 0;

  Groups(const BottleneckConvs& blk, int in_h, int in_w) : BottleneckDims(blk, in_h, in_w) {
    groups = blk.b->spec().groups;
    cg = wb / groups;
    shifted = shifted::supports(blk.b->spec()) && int64_t(H) * W >= kShiftedMinPixels;
    a_plane = shifted ? 0 : plane(int64_t(H) * W);
    pad_plane = shifted ? 3 * shifted::plane_floats(H, W) : plane(int64_t(H + 2) * wp);
    c_plane = int64_t(oh) * ow;  // f.c's input planes, as subsample() writes them
  }
  float* planes(float* scratch) const { return scratch + wb * a_plane; }
  float* stacked(float* scratch) const { return planes(scratch) + wb * pad_plane; }
  size_t floats() const { return size_t(wb) * (a_plane + pad_plane) + size_t(kc) * c_plane; }
};

// f.a's channels [c0, c1) into zero-padded planes, through f.a's output buffer at scratch.
void padded_planes(const Conv2d& a, const Groups& L, ConstCHW x, float* scratch, int c0, int c1) {
  float* fa = scratch;
  float* planes = L.planes(scratch);
  pointwise::run_channels(a.packed_weight(), a.folded_bias(), L.wb, L.cin, x.data, x.plane(), fa, L.a_plane,
                          int64_t(L.H) * L.W, c0, c1, a.spec().act);
  for (int ch = c0; ch < c1; ++ch) {
    // Only the pad cells are cleared (the scratch is shared with other layers): the top and
    // bottom rows, and between the rows each right pad cell with the next row's left one.
    float* pc = planes + ch * L.pad_plane;
    std::memset(pc, 0, sizeof(float) * size_t(L.wp + 1));
    for (int y = 0; y < L.H; ++y) {
      float* row = pc + int64_t(y + 1) * L.wp + 1;
      kern::copy_floats(row, fa + ch * L.a_plane + int64_t(y) * L.W, L.W);
      row[L.W] = row[L.W + 1] = 0.f;
    }
    std::memset(pc + int64_t(L.H + 1) * L.wp, 0, sizeof(float) * size_t(L.wp));
  }
}

// Thread t of nt: f.a's channels of groups [g0, g1), f.b on those groups, and its share of the
// strided block input under f.b's output.
void groups_share(const BottleneckConvs& blk, const Groups& L, ConstCHW x, float* scratch, int t, int nt) {
  const Conv2d &a = *blk.a, &b = *blk.b;
  const int g0 = L.groups * t / nt, g1 = L.groups * (t + 1) / nt, c0 = g0 * L.cg, c1 = g1 * L.cg;
  float* planes = L.planes(scratch);
  float* stacked = L.stacked(scratch);
  if (c1 > c0 && L.shifted) {
    pointwise::run_channels(a.packed_weight(), a.folded_bias(), L.wb, L.cin, x.data, x.plane(),
                            shifted::interior(planes, 0, L.H, L.W), L.pad_plane, int64_t(L.H) * L.W, c0, c1,
                            a.spec().act);
    for (int ch = c0; ch < c1; ++ch) shifted::complete(planes, ch, L.H, L.W);
    shifted::conv(b.spec(), b.packed_weight(), b.folded_bias(), planes, L.H, L.W, stacked, L.c_plane, g0, g1);
  } else if (c1 > c0) {
    padded_planes(a, L, x, scratch, c0, c1);
    conv_impl::channel_tile_rows(b.spec(), b.packed_weight(), b.folded_bias(), planes, L.wp, L.pad_plane,
                                 stacked, L.c_plane, L.oh, L.ow, g0, g1);
  }
  if (!blk.proj) return;
  const int i0 = L.cin * t / nt, n = L.cin * (t + 1) / nt - i0;  // its block input channels
  subsample(ConstCHW(x.channel(i0), n, L.H, L.W), b.spec().stride,
            CHW{stacked + (L.wb + i0) * L.c_plane, n, L.oh, L.ow}, 1);
}

}  // namespace

size_t bottleneck_groups_floats(const BottleneckConvs& blk, int in_h, int in_w) {
  return Groups(blk, in_h, in_w).floats();
}

void bottleneck_groups(const BottleneckConvs& blk, ConstCHW x, CHW out, float* scratch,
                       size_t scratch_floats, int threads) {
  const BottleneckStep step{blk, x, out};
  bottleneck_groups_chain(&step, 1, scratch, scratch_floats, threads);
}

void bottleneck_groups_chain(const BottleneckStep* steps, int n, float* scratch, size_t scratch_floats,
                             int threads) {
  // Checked before the team starts, so a bad step throws with nothing written.
  int nt = kern::team(threads);
  for (int i = 0; i < n; ++i) {
    const BottleneckStep& st = steps[i];
    bottleneck_check(st.convs, st.x, st.out, "bottleneck_groups");
    const Groups L(st.convs, st.x.h, st.x.w);
    if (!scratch || scratch_floats < L.floats()) throw std::invalid_argument("bottleneck_groups: scratch too small");
    const Conv2d& c = *st.convs.c;
    const int nob = (c.spec().out_c + pointwise::kOcb - 1) / pointwise::kOcb;
    // f.a's share must start on a register tile of output channels.
    const bool split = L.cg % pointwise::kOcb == 0;
    const double flops = st.convs.a->flops(st.x.h, st.x.w) + st.convs.b->flops(st.x.h, st.x.w) +
                         c.flops(st.out.h, st.out.w);
    nt = split && flops >= kern::kParallelMinFlops ? std::min({nt, L.groups, nob}) : 1;
  }
  kern::parallel(nt, [&](int t, int nt_) {
    for (int i = 0; i < n; ++i) {
      const BottleneckConvs& blk = steps[i].convs;
      const ConstCHW x = steps[i].x;
      const CHW out = steps[i].out;
      const Groups L(blk, x.h, x.w);
      // The blocks before are complete (this block's f.a reads all of its input's channels) and
      // no thread still reads the scratch this block overwrites.
      if (i > 0) kern::barrier();
      groups_share(blk, L, x, scratch, t, nt_);
      kern::barrier();  // f.c reads every group's output
      const Conv2d& c = *blk.c;
      const int out_c = c.spec().out_c, nob = (out_c + pointwise::kOcb - 1) / pointwise::kOcb;
      const int ob0 = nob * t / nt_, ob1 = nob * (t + 1) / nt_;
      if (ob1 > ob0)
        pointwise::run_channels(c.packed_weight(), c.folded_bias(), out_c, L.kc, L.stacked(scratch), L.c_plane, out.data,
                                out.plane(), out.plane(), ob0 * pointwise::kOcb,
                                std::min(out_c, ob1 * pointwise::kOcb), c.spec().act,
                                blk.proj ? nullptr : x.data, x.plane());
    }
  });
}

}  // namespace mmism
