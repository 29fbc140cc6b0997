// PhaseUpConv by output rows. Output row Y = 2u - a of channel o reads padded source rows u and
// u + 1 (a = Y & 1, u = (Y + 1) / 2), and output column X = 2v - b reads source columns v and
// v + 1 (b = X & 1, v = (X + 1) / 2). With each source row stored duplicated, dup[k] =
// row[(k + 1) / 2], tap s of every column X is dup[X + 2s]: one contiguous packet for a run of
// output columns, whose lanes alternate between phases b = 0 and b = 1. So the weights are
// packets alternating the two phases' weights, and a register tile (kOcb channels x V packets
// of one output row) is stored straight into the output with the ELU: no phase map, no
// interleave. Every output value sums from its bias in (ci, r, s) order with the same fused
// multiply-adds as the blocked pixel tiles of the 4d phase outputs: bit for bit their result.
#include "src/kernels/phase_conv.h"

// GCC 12 flags the undefined pass-through lanes of Eigen's AVX-512 pmin when the ELU is a
// constant here (a false positive, as act_packet.h notes for -Wmaybe-uninitialized).
#pragma GCC diagnostic ignored "-Wuninitialized"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "src/kernels/act_packet.h"
#include "src/kernels/row_tiles.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kOcb = 8;                  // output channels per register tile
constexpr int kV = kP >= 16 ? 3 : 1;     // packets of columns per tile (accumulators in registers)
constexpr int kMaxThreads = 8;           // per-thread rings scratch_floats() makes room for
constexpr int kBand = 8;                 // source rows per band (output rows 2 per source row)
constexpr int kMaxSteps = 4096;          // in_c * 4: the offset table lives on the stack

std::string conv_name(int in_c, int d) {
  return "PhaseUpConv(" + std::to_string(in_c) + "->" + std::to_string(d) + ")";
}

int blocks(int d) { return (d + kOcb - 1) / kOcb; }
// One duplicated source row: 2w + 3 values used, a packet of slack for outputs narrower than it.
int64_t line_floats(int w) { return (int64_t(2) * w + 3 + kP + 15) / 16 * 16; }
// Per thread: a band's kBand + 1 duplicated padded rows of every input channel, and a row for
// the padding channels of the last block (computed, never stored in out).
int64_t thread_floats(int in_c, int w) { return (kBand + 2) * int64_t(in_c) * line_floats(w); }

// dst[k] = row[(k + 1) / 2] for k <= 2n - 2 (row: n padded values), zeros up to L.
void fill_dup_line(const float* row, int n, float* dst, int64_t L) {
  using namespace Eigen::internal;
  dst[0] = row[0];
  int i = 1;  // dst[2i - 1] = dst[2i] = row[i]
  for (; i + kP / 2 <= n; i += kP / 2) pstoreu(dst + 2 * i - 1, ploaddup<Packet>(row + i));
  for (; i < n; ++i) dst[2 * i - 1] = dst[2 * i] = row[i];
  std::fill(dst + 2 * n - 1, dst + L, 0.f);
}

// kOcb channels x V packets of one output row at columns x[0..V): bias packet, then the steps
// (ci, r, s) with one weight packet per channel, ELU, stored to dst[o] + x[v].
template <int V>
__attribute__((noinline)) void row_tile(const float* ring, const int64_t* off, int steps, const float* w,
                                        const float* bias, const int* x, float* const* dst) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = ploadu<Packet>(bias + o * kP);
  for (int st = 0; st < steps; ++st, w += kOcb * kP) {
    const float* src = ring + off[st];
    Packet in[V];
    for (int v = 0; v < V; ++v) in[v] = ploadu<Packet>(src + x[v]);
    for (int o = 0; o < kOcb; ++o) {
      const Packet wv = ploadu<Packet>(w + o * kP);
      for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, in[v], acc[o][v]);
    }
  }
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) pstoreu(dst[o] + x[v], kern::act_packet(Act::ELU, acc[o][v]));
}

}  // namespace

PhaseUpConv::PhaseUpConv(int in_c, int d, const std::vector<float>& weight, const std::vector<float>& bias)
    : in_c_(in_c), d_(d) {
  const std::string name = conv_name(in_c, d);
  if (in_c <= 0 || in_c * 4 > kMaxSteps || d <= 0 || d % 2 != 0)
    throw std::invalid_argument(name + ": need 0 < in_c <= " + std::to_string(kMaxSteps / 4) + " and an even d > 0");
  const size_t per = size_t(in_c) * 4;  // one output channel's 2x2 weights
  if (weight.size() != size_t(4) * d * per || bias.size() != size_t(4) * d)
    throw std::invalid_argument(name + ": weight must have " + std::to_string(4 * d * per) +
                                " values and bias " + std::to_string(4 * d));
  // [a][block][step = (ci, r, s)][o < kOcb][lane]: lane l holds phase (a, l & 1) of channel
  // block * kOcb + o (zero past d).
  const int nb = blocks(d), steps = in_c * 4;
  packed_.assign(size_t(2) * nb * steps * kOcb * kP, 0.f);
  bias_.assign(size_t(2) * nb * kOcb * kP, 0.f);
  for (int a = 0; a < 2; ++a)
    for (int ob = 0; ob < nb; ++ob)
      for (int o = 0; o < kOcb && ob * kOcb + o < d; ++o)
        for (int l = 0; l < kP; ++l) {
          const size_t from = size_t(2 * a + (l & 1)) * d + ob * kOcb + o;
          bias_[((size_t(a) * nb + ob) * kOcb + o) * kP + l] = bias[from];
          for (int st = 0; st < steps; ++st)
            packed_[(((size_t(a) * nb + ob) * steps + st) * kOcb + o) * kP + l] = weight[from * per + st];
        }
}

size_t PhaseUpConv::scratch_floats(int, int w) const { return size_t(kMaxThreads) * thread_floats(in_c_, w); }

double PhaseUpConv::flops(int h, int w) const {
  return 2.0 * 4 * d_ * in_c_ * 4 * double(h + 1) * (w + 1);
}

void PhaseUpConv::run(ConstCHW in, CHW out, float* scratch, int threads) const {
  // The messages are built only on error: run() allocates nothing.
  if (!in.data || !out.data) throw std::invalid_argument(conv_name(in_c_, d_) + ": null tensor view");
  if (in.c != in_c_ || in.h < 3 || in.w < 3)
    throw std::invalid_argument(conv_name(in_c_, d_) + ": input must be " + std::to_string(in_c_) + " x (h+2) x (w+2), h, w >= 1");
  if (out.c != d_ || out.h != 2 * (in.h - 2) || out.w != 2 * (in.w - 2))
    throw std::invalid_argument(conv_name(in_c_, d_) + ": output must be " + std::to_string(d_) + "x" +
                                std::to_string(2 * (in.h - 2)) + "x" + std::to_string(2 * (in.w - 2)));
  if (!scratch) throw std::invalid_argument(conv_name(in_c_, d_) + ": scratch required");
  const int w = in.w - 2, ow = out.w, oh = out.h, nb = blocks(d_), steps = in_c_ * 4;
  const int64_t L = line_floats(w), per_thread = thread_floats(in_c_, w);
  const int nt = flops(in.h - 2, w) < kern::kParallelMinFlops ? 1 : std::max(1, std::min({threads, kMaxThreads, oh}));
  kern::parallel(nt, [&](int t, int n) {
    float* ring = scratch + t * per_thread;  // [source row of the band][ci][L]
    float* spare = ring + (kBand + 1) * int64_t(in_c_) * L;
    int64_t off[kMaxSteps];  // step (ci, r, s) -> its line of the band's first source row
    for (int ci = 0; ci < in_c_; ++ci)
      for (int r = 0; r < 2; ++r)
        for (int s = 0; s < 2; ++s) off[(ci * 2 + r) * 2 + s] = (r * int64_t(in_c_) + ci) * L + 2 * s;
    const int y0 = oh * t / n, y1 = oh * (t + 1) / n;
    // Bands of kBand source rows u (output rows 2u - 1 and 2u): each weight block then serves
    // the band's rows while it is in L1 (its packets are kP times the broadcast weights).
    for (int u0 = (y0 + 1) >> 1; u0 <= y1 >> 1 && u0 <= oh / 2; u0 += kBand) {
      const int u1 = std::min(u0 + kBand, (y1 >> 1) + 1);  // source rows u0 .. u1 (inclusive)
      for (int j = u0; j <= u1; ++j)
        for (int ci = 0; ci < in_c_; ++ci)
          fill_dup_line(in.channel(ci) + int64_t(j) * in.w, in.w, ring + ((j - u0) * int64_t(in_c_) + ci) * L, L);
      for (int a = 0; a < 2; ++a)
        for (int ob = 0; ob < nb; ++ob) {
          const float* wb = packed_.data() + (size_t(a) * nb + ob) * steps * kOcb * kP;
          const float* bb = bias_.data() + (size_t(a) * nb + ob) * kOcb * kP;
          for (int u = u0; u < u1; ++u) {
            const int Y = 2 * u - a;
            if (Y < y0 || Y >= y1) continue;
            float* dst[kOcb];
            for (int o = 0; o < kOcb; ++o)
              dst[o] = ob * kOcb + o < d_ ? out.channel(ob * kOcb + o) + int64_t(Y) * ow : spare;
            const float* src = ring + (u - u0) * int64_t(in_c_) * L;
            kern::for_each_row_tile<kOcb, kV, kP>(ow, dst, [&](auto packets, const int* xs, float* const* d) {
              row_tile<decltype(packets)::value>(src, off, steps, wb, bb, xs, d);
            });
          }
        }
    }
  });
}

}  // namespace mmism
