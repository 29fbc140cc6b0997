// Internal (kernel .cpp files only): activations on one SIMD packet, so conv epilogues apply
// bias + activation in registers and no scalar libm call is ever made on a hot path.
#pragma once
// GCC 12 flags uninitialised lanes inside Eigen's AVX-512 packet intrinsics (false positives:
// the undefined pass-through lanes of pmin / pmax / the transposes, more of them since the tiles
// take their activation as a constant).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <Eigen/Core>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "src/kernels/activation.h"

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

// f(std::integral_constant<Act, act>{}): a tile kernel takes its activation as a template
// argument, so its epilogue is straight-line code on registers. With a runtime one, GCC kept the
// accumulators in a stack array and looped over it with the switch inside.
template <class F>
inline void with_act(Act act, F&& f) {
  switch (act) {
    case Act::None: return f(std::integral_constant<Act, Act::None>{});
    case Act::ReLU: return f(std::integral_constant<Act, Act::ReLU>{});
    case Act::ELU: return f(std::integral_constant<Act, Act::ELU>{});
    case Act::SiLU: return f(std::integral_constant<Act, Act::SiLU>{});
    case Act::Sigmoid: return f(std::integral_constant<Act, Act::Sigmoid>{});
  }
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

// Copies n floats (n < 0 copies nothing). For the short rows of small maps (n ~ 8-64) this
// beats a libc memcpy call: fixed-size chunks, the last one overlapping.
inline void copy_floats(float* dst, const float* src, int n) {
  if (n >= 8) {
    int i = 0;
    for (; i + 8 <= n; i += 8) std::memcpy(dst + i, src + i, 32);
    if (i < n) std::memcpy(dst + n - 8, src + n - 8, 32);
    return;
  }
  if (n >= 4) {
    std::memcpy(dst, src, 16);
    std::memcpy(dst + n - 4, src + n - 4, 16);
    return;
  }
  if (n > 0) dst[0] = src[0];
  if (n > 1) dst[1] = src[1];
  if (n > 2) dst[2] = src[2];
}

}  // namespace kern
}  // namespace mmism
