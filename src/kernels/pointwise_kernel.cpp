// Register-tiled pointwise kernel, see pointwise_kernel.h.
#include "src/kernels/pointwise_kernel.h"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "src/kernels/act_packet.h"
#include "src/kernels/tile_fma.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace pointwise {
namespace {

using kern::Packet;
constexpr int kP = kern::kPacket;
constexpr int kV = 3;           // pixel packets per register tile
constexpr int kCols = kV * kP;  // columns per register tile

// One 8 x (V packets) tile: acc = bias + sum_k w[k][0..8] * x[k][0..V*P]. With `next`, the next
// output-channel block's K x 8 weights are requested while this one computes, one 64-byte line
// every two steps (the rate the steps read their own) rather than all at once: on small maps
// (RegNet's last stage: one column tile) every weight is read once, from memory, and the
// hardware prefetcher stops at each 4 KiB page; later column tiles find the weights in cache,
// so only the first tile of a call asks (the others request the line they read anyway). One
// loop over all of K: split into slices with the requests between them, the compiler stored
// and reloaded all 24 accumulators around every slice.
constexpr int kLineFloats = 16;  // floats per 64-byte line: two steps of weights
static_assert(kLineFloats == 2 * kOcb, "one line of weights per two steps");
template <int V>
inline void tile(const float* w, int K, const float* x, int64_t ldx, const float* bias,
                 Packet (&acc)[kOcb][V], const float* next) {
  using namespace Eigen::internal;
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = pset1<Packet>(bias[o]);
  const float* pf = next ? next : w;
  const int64_t pf_step = next ? kLineFloats : 0;
  // K >= 1 (run_block sends K = 0 elsewhere), and one loop with no tail step after it: with a
  // path that skips the loop or a tail after it, GCC merged the paths through a stack copy of
  // the accumulators (24 stores and loads a tile, on top of the epilogue's).
  int k = 0;
  do {
    if ((k & 1) == 0) {
      __builtin_prefetch(pf, 0, 3);
      pf += pf_step;
    }
    kern::tile_fma_step(x + k * ldx, w, acc);
    ++k;
    w += kOcb;
  } while (k < K);
}

// A residual to add before the activation (res == nullptr: none): out = act(W x + bias + res).
struct Residual {
  const float* res = nullptr;
  int64_t ldr = 0;
};

// The activation and whether a residual is added are template arguments (kern::with_act): with
// them at run time, GCC kept the 24 accumulators in a stack array and ran the epilogue as a loop
// with the switch inside (about 120 loads and stores a tile, as long as 10 of its K steps: a 1x1
// conv with K = 32 ran at 155 GFLOP/s).
template <int V, Act A, bool kResidual>
void full_tiles_act(const float* packed, const float* bias8, int n_oc, int K, const float* x,
                    int64_t ldx, float* out, int64_t ldo, Residual r, const float* next) {
  using namespace Eigen::internal;
  Packet acc[kOcb][V];
  tile<V>(packed, K, x, ldx, bias8, acc, next);
  // Every row adds a residual row, rows past n_oc (never stored) channel 0's: no branch, so the
  // accumulators keep constant indices (registers).
  if (kResidual)
    for (int o = 0; o < kOcb; ++o) {
      const float* rr = r.res + (o < n_oc ? o : 0) * r.ldr;
      for (int v = 0; v < V; ++v) acc[o][v] = padd(acc[o][v], ploadu<Packet>(rr + v * kP));
    }
  for (int o = 0; o < kOcb; ++o)
    for (int v = 0; v < V; ++v) acc[o][v] = kern::act_packet(A, acc[o][v]);
  if (n_oc == kOcb) {
    for (int o = 0; o < kOcb; ++o)
      for (int v = 0; v < V; ++v) pstoreu(out + o * ldo + v * kP, acc[o][v]);
  } else {
    alignas(64) float buf[kOcb][V * kP];
    for (int o = 0; o < kOcb; ++o)
      for (int v = 0; v < V; ++v) pstoreu(&buf[o][v * kP], acc[o][v]);
    for (int o = 0; o < n_oc; ++o) std::memcpy(out + o * ldo, buf[o], sizeof(float) * V * kP);
  }
}

template <int V>
void full_tiles(const float* packed, const float* bias8, int n_oc, int K, const float* x,
                int64_t ldx, float* out, int64_t ldo, Act act, Residual r, const float* next) {
  auto act_of = [&](auto res) {
    kern::with_act(act, [&](auto a) {
      full_tiles_act<V, decltype(a)::value, decltype(res)::value>(packed, bias8, n_oc, K, x, ldx, out, ldo, r, next);
    });
  };
  if (r.res)
    act_of(std::true_type{});
  else
    act_of(std::false_type{});
}

// Fewer columns than one packet: scalar (only tiny maps get here). Output channels [oc0, oc1).
void scalar_columns(const float* packed, const float* bias, int oc0, int oc1, int K, const float* x,
                    int64_t ldx, float* out, int64_t ldo, int ncols, Act act, Residual r) {
  for (int oc = oc0; oc < oc1; ++oc) {
    const float* w = packed + size_t(oc / kOcb) * K * kOcb + oc % kOcb;
    float* d = out + oc * ldo;
    for (int j = 0; j < ncols; ++j) {
      float sum = 0.f;
      for (int k = 0; k < K; ++k) sum += w[k * kOcb] * x[k * ldx + j];
      d[j] = r.res ? (sum + bias[oc]) + r.res[oc * r.ldr + j] : sum;
    }
    kern::bias_act_span(act, r.res ? 0.f : bias[oc], d, ncols);
  }
}


// The output rows [o0, o1) of the column tile at out, requested for writing ahead of their
// stores: on large maps (RegNet's first stages) every tile writes one short run into each of
// out_c planes last touched a frame ago, more streams than the hardware prefetcher follows.
constexpr int kOutPrefetchTiles = 2;
void prefetch_out_tile(float* out, int64_t ldo, int o0, int o1) {
  for (int o = o0; o < o1; ++o)
    for (int j = 0; j < kCols; j += 16) __builtin_prefetch(out + o * ldo + j, 1, 3);
}

// Columns [c0, c1) and output-channel blocks [ob0, ob1).
void run_block(const float* packed, const float* bias, int out_c, int in_c, const float* x,
               int64_t ldx, float* out, int64_t ldo, int64_t c0, int64_t c1, int ob0, int ob1,
               Act act, Residual r = {}) {
  if (in_c < 1) {  // no reduction: act(bias + residual); the tiles need K >= 1
    Residual rc = r;
    if (rc.res) rc.res += c0;
    scalar_columns(packed, bias, ob0 * kOcb, std::min(out_c, ob1 * kOcb), 0, x + c0, ldx, out + c0, ldo,
                   int(c1 - c0), act, rc);
    return;
  }
  float bias8[kOcb];
  auto block = [&](int ob, int64_t c, auto tiles, const float* next = nullptr) {
    const int n_oc = std::min(kOcb, out_c - ob * kOcb);
    for (int o = 0; o < kOcb; ++o) bias8[o] = o < n_oc ? bias[ob * kOcb + o] : 0.f;
    Residual rt = r;
    if (rt.res) rt.res += int64_t(ob) * kOcb * rt.ldr + c;
    tiles(packed + size_t(ob) * in_c * kOcb, bias8, n_oc, in_c, x + c, ldx,
          out + int64_t(ob) * kOcb * ldo + c, ldo, act, rt, next);
  };
  // Column tiles outermost, output-channel blocks inside: a tile's input rows stay in L1
  // while every block of weights passes over them.
  int64_t c = c0;
  for (; c + kCols <= c1; c += kCols) {
    if (c + (kOutPrefetchTiles + 1) * kCols <= c1)
      prefetch_out_tile(out + c + kOutPrefetchTiles * kCols, ldo, ob0 * kOcb, std::min(out_c, ob1 * kOcb));
    for (int ob = ob0; ob < ob1; ++ob)
      block(ob, c, full_tiles<kV>, c == c0 && ob + 1 < ob1 ? packed + size_t(ob + 1) * in_c * kOcb : nullptr);
  }
  for (; c + kP <= c1; c += kP)
    for (int ob = ob0; ob < ob1; ++ob) block(ob, c, full_tiles<1>);
  if (c < c1) {
    if (c1 - c0 >= kP) {
      // Ragged end: one more packet tile ending at c1, overlapping columns already done
      // (recomputed to the same values, inside this call's own range).
      for (int ob = ob0; ob < ob1; ++ob) block(ob, c1 - kP, full_tiles<1>);
    } else {
      Residual rc = r;
      if (rc.res) rc.res += c;
      scalar_columns(packed, bias, ob0 * kOcb, std::min(out_c, ob1 * kOcb), in_c, x + c, ldx, out + c,
                     ldo, int(c1 - c), act, rc);
    }
  }
}

}  // namespace

size_t packed_floats(int out_c, int in_c) {
  return size_t((out_c + kOcb - 1) / kOcb) * in_c * kOcb;
}

void pack(const float* w, int out_c, int in_c, float* packed) {
  const int nob = (out_c + kOcb - 1) / kOcb;
  for (int ob = 0; ob < nob; ++ob)
    for (int k = 0; k < in_c; ++k)
      for (int o = 0; o < kOcb; ++o) {
        const int oc = ob * kOcb + o;
        packed[(size_t(ob) * in_c + k) * kOcb + o] = oc < out_c ? w[size_t(oc) * in_c + k] : 0.f;
      }
}

void run_columns(const float* packed, const float* bias, int out_c, int in_c, const float* x,
                 int64_t ldx, float* out, int64_t ldo, int64_t c0, int64_t c1, Act act,
                 const float* residual, int64_t ldr) {
  run_block(packed, bias, out_c, in_c, x, ldx, out, ldo, c0, c1, 0, (out_c + kOcb - 1) / kOcb, act,
            Residual{residual, ldr});
}

void run_channels(const float* packed, const float* bias, int out_c, int in_c, const float* x, int64_t ldx,
                  float* out, int64_t ldo, int64_t n, int oc0, int oc1, Act act, const float* residual,
                  int64_t ldr) {
  run_block(packed, bias, out_c, in_c, x, ldx, out, ldo, 0, n, oc0 / kOcb, (oc1 + kOcb - 1) / kOcb, act,
            Residual{residual, ldr});
}

void run(const float* packed, const float* bias, int out_c, int in_c, const float* x, int64_t ldx,
         float* out, int64_t ldo, int64_t n, Act act, int threads, const float* residual,
         int64_t ldr) {
  const Residual r{residual, ldr};
  const int nob = (out_c + kOcb - 1) / kOcb;
  const int64_t tiles = (n + kP - 1) / kP;
  const bool par = threads > 1 && (tiles >= 2 || nob >= 2) &&
                   2.0 * double(n) * out_c * in_c >= kern::kParallelMinFlops;
  // Few columns (RegNet's last stage has 48): split the output channels instead, so the
  // threads get equal shares and each keeps whole register tiles.
  const bool split_oc = n < int64_t(kCols) * 2 * kern::team(threads) && nob >= 2 * kern::team(threads);
  kern::parallel(par ? threads : 1, [&](int t, int nt) {
    if (split_oc) {
      const int ob0 = int(int64_t(nob) * t / nt), ob1 = int(int64_t(nob) * (t + 1) / nt);
      if (ob1 > ob0) run_block(packed, bias, out_c, in_c, x, ldx, out, ldo, 0, n, ob0, ob1, act, r);
    } else {
      // Split on whole packets so only the last range has a ragged tail.
      const int64_t c0 = std::min(n, tiles * t / nt * kP), c1 = std::min(n, tiles * (t + 1) / nt * kP);
      if (c1 > c0) run_block(packed, bias, out_c, in_c, x, ldx, out, ldo, c0, c1, 0, nob, act, r);
    }
  });
}

}  // namespace pointwise
}  // namespace mmism
