#include "src/kernels/xyz_linear_relu.h"

#include "src/kernels/point_common.h"

namespace mmism {

void xyz_linear_relu(float gx, float gy, float gz, const float* W, const float* f, const float* b, float* h,
                     int n) {
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const float* W0 = W;
  const float* W1 = W + n;
  const float* W2 = W + 2 * n;
  const Packet vx = pset1<Packet>(gx), vy = pset1<Packet>(gy), vz = pset1<Packet>(gz);
  const Packet zero = pset1<Packet>(0.f);
  for (int c = 0; c < n; c += kP) {
    Packet v = padd(padd(pmul(vx, ploadu<Packet>(W0 + c)), pmul(vy, ploadu<Packet>(W1 + c))),
                    pmul(vz, ploadu<Packet>(W2 + c)));
    if (f) v = padd(ploadu<Packet>(f + c), v);
    v = padd(v, ploadu<Packet>(b + c));
    pstoreu(h + c, pmax(zero, v));  // NaN -> 0 (pmax(a, b) is b when either is NaN), as below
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

}  // namespace mmism
