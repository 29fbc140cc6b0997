#include "src/kernels/bilinear_gather.h"

#include <algorithm>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

// One tap mix in float64; the single definition both paths round the same way through.
inline double mix(const double* w, double p00, double p01, double p10, double p11) {
  const double top = w[0] * p00 + w[1] * p01;
  const double bot = w[0] * p10 + w[1] * p11;
  return w[2] * top + w[3] * bot;
}

// Point b's output row: rows[b], or b without rows.
inline float* out_row(float* out, int64_t ldo, const int32_t* rows, int b) {
  return out + int64_t(rows ? rows[b] : b) * ldo;
}

void gather(ConstCHW planes, const BilinearTap* taps, const int32_t* rows, int n, float* out, int64_t ldo) {
  using namespace Eigen::internal;
  using PacketD = packet_traits<double>::type;
  constexpr int kD = packet_traits<double>::size;
  const int C = planes.c;
  int b0 = 0;
  // kD points at a time: their weights stay in registers over all channels; the taps are
  // gathered (no portable vector gather), the float64 blend runs on packets.
  for (; kD > 1 && b0 + kD <= n; b0 += kD) {
    alignas(64) double wt[4][kD];
    for (int b = 0; b < kD; ++b)
      for (int t = 0; t < 4; ++t) wt[t][b] = taps[b0 + b].w[t];
    PacketD w[4];
    for (int t = 0; t < 4; ++t) w[t] = pload<PacketD>(wt[t]);
    float* dst[kD];
    for (int b = 0; b < kD; ++b) dst[b] = out_row(out, ldo, rows, b0 + b);
    for (int c = 0; c < C; ++c) {
      const float* p = planes.channel(c);
      alignas(64) double v[4][kD];
      for (int b = 0; b < kD; ++b)
        for (int t = 0; t < 4; ++t) v[t][b] = double(p[taps[b0 + b].off[t]]);
      const PacketD top = padd(pmul(w[0], pload<PacketD>(v[0])), pmul(w[1], pload<PacketD>(v[1])));
      const PacketD bot = padd(pmul(w[0], pload<PacketD>(v[2])), pmul(w[1], pload<PacketD>(v[3])));
      alignas(64) double r[kD];
      pstore(r, padd(pmul(w[2], top), pmul(w[3], bot)));
      for (int b = 0; b < kD; ++b) dst[b][c] = float(r[b]);
    }
  }
  for (; b0 < n; ++b0) bilinear_gather_naive(planes, taps + b0, 1, out_row(out, ldo, rows, b0), ldo);
}

}  // namespace

void bilinear_gather(ConstCHW planes, const BilinearTap* taps, int n, float* out, int64_t ldo) {
  gather(planes, taps, nullptr, n, out, ldo);
}

void bilinear_gather_rows(ConstCHW planes, const BilinearTap* taps, const int32_t* rows, int n, float* out,
                          int64_t ldo) {
  gather(planes, taps, rows, n, out, ldo);
}

void bilinear_gather_naive(ConstCHW planes, const BilinearTap* taps, int n, float* out, int64_t ldo) {
  for (int c = 0; c < planes.c; ++c) {
    const float* p = planes.channel(c);
    for (int b = 0; b < n; ++b) {
      const int32_t* o = taps[b].off;
      out[int64_t(b) * ldo + c] = float(mix(taps[b].w, p[o[0]], p[o[1]], p[o[2]], p[o[3]]));
    }
  }
}

}  // namespace mmism
