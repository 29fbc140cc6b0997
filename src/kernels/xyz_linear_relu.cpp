#include "src/kernels/xyz_linear_relu.h"

#include <algorithm>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::Packet;
constexpr int kP = pointops::kPacket;

// One packet of columns c: the xyz part, then + f (when given), + b, ReLU.
inline Packet layer1_packet(const Packet& vx, const Packet& vy, const Packet& vz, const float* W, int n, int c,
                            const Packet* f, const float* b) {
  using namespace Eigen::internal;
  Packet v = padd(padd(pmul(vx, ploadu<Packet>(W + c)), pmul(vy, ploadu<Packet>(W + n + c))),
                  pmul(vz, ploadu<Packet>(W + 2 * n + c)));
  if (f) v = padd(*f, v);
  v = padd(v, ploadu<Packet>(b + c));
  return pmax(pset1<Packet>(0.f), v);  // NaN -> 0 (pmax(a, b) is b when either is NaN), as below
}

}  // namespace

void xyz_linear_relu(float gx, float gy, float gz, const float* W, const float* f, const float* b, float* h,
                     int n) {
  using namespace Eigen::internal;
  const Packet vx = pset1<Packet>(gx), vy = pset1<Packet>(gy), vz = pset1<Packet>(gz);
  for (int c = 0; c < n; c += kP) {
    const Packet fv = f ? ploadu<Packet>(f + c) : Packet();
    pstoreu(h + c, layer1_packet(vx, vy, vz, W, n, c, f ? &fv : nullptr, b));
  }
}

void xyz_linear_relu_naive(float gx, float gy, float gz, const float* W, const float* f, const float* b,
                           float* h, int n) {
  for (int c = 0; c < n; ++c) {
    float v = (gx * W[c] + gy * W[n + c]) + gz * W[2 * n + c];
    if (f) v = f[c] + v;
    v = v + b[c];
    h[c] = v > 0.f ? v : 0.f;
  }
}

namespace {

// The rows of grouped_layer1 after their relative positions (px, py, pz: one packet of rows).
// NP > 0: n = NP packets, whose weights and bias stay in registers over the rows (sa1's 64
// columns on AVX-512: 16 registers) instead of being loaded again for every row; NP = 0: any n.
template <int NP>
inline void layer1_rows(const GroupSource& src, const Layer1Weights& w, const int32_t* ids, int q0, int nq,
                        int nrows, const float* px, const float* py, const float* pz, float* H, int64_t ldh) {
  using namespace Eigen::internal;
  const int n = NP > 0 ? NP * kP : w.n;
  constexpr int kHeld = NP > 0 ? NP : 1;
  Packet w0[kHeld], w1[kHeld], w2[kHeld], b[kHeld];
  for (int v = 0; v < NP; ++v) {
    w0[v] = ploadu<Packet>(w.w + v * kP), w1[v] = ploadu<Packet>(w.w + n + v * kP);
    w2[v] = ploadu<Packet>(w.w + 2 * n + v * kP), b[v] = ploadu<Packet>(w.b + v * kP);
  }
  const Packet zero = pset1<Packet>(0.f);
  for (int l = 0; l < nq; ++l) {
    const int q = q0 + l;
    const int64_t p = ids[q];
    const Packet vx = pset1<Packet>(px[l]), vy = pset1<Packet>(py[l]), vz = pset1<Packet>(pz[l]);
    float* h = H + int64_t(q) * ldh;
    const float* f = nullptr;
    if (src.pf) {
      if (!src.by_row && q + 4 < nrows)  // pf rows are scattered over a table larger than L2
        pointops::prefetch(src.pf + int64_t(ids[q + 4]) * src.ldpf, n);
      f = src.pf + (src.by_row ? q : p) * src.ldpf;
    }
    if (NP > 0) {
      // layer1_packet's operations in its order, on the held weights.
#pragma GCC unroll 4
      for (int v = 0; v < NP; ++v) {
        Packet t = padd(padd(pmul(vx, w0[v]), pmul(vy, w1[v])), pmul(vz, w2[v]));
        if (f) t = padd(ploadu<Packet>(f + v * kP), t);
        pstoreu(h + v * kP, pmax(zero, padd(t, b[v])));
      }
    } else if (f) {
      for (int c = 0; c < n; c += kP) {
        const Packet fv = ploadu<Packet>(f + c);
        pstoreu(h + c, layer1_packet(vx, vy, vz, w.w, n, c, &fv, w.b));
      }
    } else {
      for (int c = 0; c < n; c += kP) pstoreu(h + c, layer1_packet(vx, vy, vz, w.w, n, c, nullptr, w.b));
    }
  }
}

}  // namespace

void grouped_layer1(const GroupSource& src, const Layer1Weights& w, const float* centre, float r,
                    const int32_t* ids, int nrows, float* H, int64_t ldh) {
  using namespace Eigen::internal;
  const Packet cx = pset1<Packet>(centre[0]), cy = pset1<Packet>(centre[1]), cz = pset1<Packet>(centre[2]);
  const Packet vr = pset1<Packet>(r);
  // Weights held in registers: 4 packets x (3 weights + bias) of the 32 registers of AVX-512 /
  // NEON (sa1's 64 columns at 16 lanes).
  constexpr bool kHold4 = EIGEN_ARCH_DEFAULT_NUMBER_OF_REGISTERS >= 32;
  alignas(64) float px[kP], py[kP], pz[kP];
  for (int q0 = 0; q0 < nrows; q0 += kP) {
    // The relative positions of a packet of rows at once (IEEE division on every packet ISA:
    // x86 and aarch64), then the rows one by one.
    const int nq = std::min(kP, nrows - q0);
    for (int l = 0; l < kP; ++l) {
      const float* p = src.xyz + int64_t(ids[q0 + std::min(l, nq - 1)]) * src.xs;
      px[l] = p[0], py[l] = p[1], pz[l] = p[2];
    }
    pstore(px, pdiv(psub(pload<Packet>(px), cx), vr));
    pstore(py, pdiv(psub(pload<Packet>(py), cy), vr));
    pstore(pz, pdiv(psub(pload<Packet>(pz), cz), vr));
    if (kHold4 && w.n == 4 * kP)
      layer1_rows<4>(src, w, ids, q0, nq, nrows, px, py, pz, H, ldh);
    else if (w.n == 2 * kP)
      layer1_rows<2>(src, w, ids, q0, nq, nrows, px, py, pz, H, ldh);
    else
      layer1_rows<0>(src, w, ids, q0, nq, nrows, px, py, pz, H, ldh);
  }
}

}  // namespace mmism
