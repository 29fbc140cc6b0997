// Grouped 3x3 conv on shifted planes, see shifted_planes.h.
#include "src/kernels/shifted_planes.h"

#include <algorithm>

#include "src/kernels/act_packet.h"
#include "src/kernels/conv2d_impl.h"
#include "src/kernels/tile_fma.h"

namespace mmism {
namespace shifted {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kOcb = 8;        // output channels per tile: pixel_tile_weights()' blocks
constexpr int kV = 3;          // pixel packets per tile
constexpr int kMaxSteps = 1024;  // (ci, tap) steps of a group on the stack

// One tile: acc = bias, then += w[st] x[off[st] ..] for every step; stored as act(acc) into the
// 8 output planes. The accumulators stay in registers: noinline, the activation a template
// argument (kern::with_act), and a step loop that runs at least once (steps = 9 x input channels).
template <int V, Act A>
__attribute__((noinline)) void tile_act(const float* x, const int64_t* off, int steps, const float* w,
                                        int64_t wstep, const float* bias8, float* out, int64_t out_plane) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(bias8[o]);
  int st = 0;
  do {
    kern::tile_fma_step(x + off[st], w, acc);
    w += wstep;
  } while (++st < steps);
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(out + o * out_plane + v * kP, kern::act_packet(A, acc[o][v]));
}
template <int V>
void tile(const float* x, const int64_t* off, int steps, const float* w, int64_t wstep, const float* bias8,
          Act act, float* out, int64_t out_plane) {
  kern::with_act(act, [&](auto a) { tile_act<V, decltype(a)::value>(x, off, steps, w, wstep, bias8, out, out_plane); });
}

void zero(float* p, int n) { std::fill_n(p, n, 0.f); }

}  // namespace

bool supports(const Conv2d::Spec& s) {
  const int cin_g = s.in_c / s.groups, cout_g = s.out_c / s.groups;
  return s.kh == 3 && s.kw == 3 && s.stride == 1 && s.pad == 1 && s.dilation == 1 &&
         s.pad_mode == PadMode::Zero && cout_g % kOcb == 0 && cin_g * 9 <= kMaxSteps &&
         conv_impl::choose_path(s) == conv_impl::Path::Blocked;
}

int64_t plane_floats(int h, int w) { return (int64_t(h + 2) * w + 15) / 16 * 16; }

void complete(float* planes, int ch, int h, int w) {
  const int64_t P = plane_floats(h, w), n = int64_t(h) * w;
  float* x0 = planes + 3 * int64_t(ch) * P;
  float* x1 = x0 + P;
  float* x2 = x1 + P;
  for (float* x : {x0, x1, x2}) {
    zero(x, w);
    zero(x + (h + 1) * int64_t(w), w);
  }
  // x0 = the input moved one column right (column 0 zero), x2 one column left (column w-1 zero).
  kern::copy_floats(x0 + w + 1, x1 + w, int(n - 1));
  kern::copy_floats(x2 + w, x1 + w + 1, int(n - 1));
  for (int y = 1; y <= h; ++y) {
    x0[int64_t(y) * w] = 0.f;
    x2[int64_t(y) * w + w - 1] = 0.f;
  }
}

void conv(const Conv2d::Spec& s, const float* packed_weight, const float* bias, const float* planes,
          int h, int w, float* out, int64_t out_plane, int g0, int g1) {
  const int cin_g = s.in_c / s.groups, cout_g = s.out_c / s.groups, steps = cin_g * 9;
  const int64_t P = plane_floats(h, w), n = int64_t(h) * w;
  int64_t off[kMaxSteps];
  for (int ci = 0; ci < cin_g; ++ci)
    for (int ky = 0; ky < 3; ++ky)
      for (int kx = 0; kx < 3; ++kx) off[(ci * 3 + ky) * 3 + kx] = (3 * int64_t(ci) + kx) * P + int64_t(ky) * w;
  for (int grp = g0; grp < g1; ++grp) {
    const float* x = planes + 3 * int64_t(grp) * cin_g * P;
    for (int ob = 0; ob < cout_g / kOcb; ++ob) {
      int64_t wstep;
      const float* wt = conv_impl::pixel_tile_weights(s, packed_weight, grp, ob, &wstep);
      const float* b8 = bias + grp * cout_g + ob * kOcb;
      float* o = out + (int64_t(grp) * cout_g + ob * kOcb) * out_plane;
      int64_t p = 0;
      for (; p + kV * kP <= n; p += kV * kP) tile<kV>(x + p, off, steps, wt, wstep, b8, s.act, o + p, out_plane);
      for (; p + kP <= n; p += kP) tile<1>(x + p, off, steps, wt, wstep, b8, s.act, o + p, out_plane);
      // Ragged end: one packet ending at n, over pixels already done (the same values again).
      if (p < n) tile<1>(x + n - kP, off, steps, wt, wstep, b8, s.act, o + n - kP, out_plane);
    }
  }
}

}  // namespace shifted
}  // namespace mmism
