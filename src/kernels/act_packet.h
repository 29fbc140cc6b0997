// Internal (kernel .cpp files only): activations on one SIMD packet, so conv epilogues apply
// bias + activation in registers and no scalar libm call is ever made on a hot path.
#pragma once
// GCC 12 flags uninitialised lanes inside Eigen's AVX-512 packet intrinsics (false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <Eigen/Core>
#include <cstdint>
#include <cstring>

#include "kernels/activation.h"

namespace mmism {
namespace kern {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacket = Eigen::internal::packet_traits<float>::size;

inline Packet act_packet(Act act, const Packet& x) {
  using namespace Eigen::internal;
  const Packet zero = pset1<Packet>(0.f);
  switch (act) {
    case Act::ReLU:
      return pmax(x, zero);
    case Act::ELU:  // max(x,0) + exp(min(x,0)) - 1: exactly x for x > 0
      return padd(pmax(x, zero), psub(pexp(pmin(x, zero)), pset1<Packet>(1.f)));
    case Act::SiLU:
      return pmul(x, scalar_logistic_op<float>().packetOp(x));
    case Act::Sigmoid:
      return scalar_logistic_op<float>().packetOp(x);
    case Act::None:
      break;
  }
  return x;
}

// x[i] = act(x[i] + b) for i < n, tail through a padded packet.
inline void bias_act_span(Act act, float b, float* x, int64_t n) {
  using namespace Eigen::internal;
  const Packet bv = pset1<Packet>(b);
  int64_t i = 0;
  for (; i + kPacket <= n; i += kPacket) pstoreu(x + i, act_packet(act, padd(ploadu<Packet>(x + i), bv)));
  if (i < n) {
    alignas(64) float buf[kPacket] = {};
    std::memcpy(buf, x + i, sizeof(float) * size_t(n - i));
    pstore(buf, act_packet(act, padd(pload<Packet>(buf), bv)));
    std::memcpy(x + i, buf, sizeof(float) * size_t(n - i));
  }
}

}  // namespace kern
}  // namespace mmism
