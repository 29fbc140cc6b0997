// Internal (kernel .cpp files only): the inner step of the register-tiled convolutions (pointwise
// and blocked direct): O output channels x V packets of pixels accumulate O broadcast weights
// times V input packets.
#pragma once
#include "src/kernels/act_packet.h"

namespace mmism {
namespace kern {

// acc[o][v] += w[o] * src[v * kPacket .. (v + 1) * kPacket) for o < O, v < V.
template <int O, int V>
inline void tile_fma_step(const float* src, const float* w, Packet (&acc)[O][V]) {
  using namespace Eigen::internal;
  Packet x[V];
  for (int v = 0; v < V; ++v) x[v] = ploadu<Packet>(src + v * kPacket);
  for (int o = 0; o < O; ++o) {
    const Packet wv = pset1<Packet>(w[o]);
    for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, x[v], acc[o][v]);
  }
}

// The same with packet v at src + off[v] (row tiles: packets of whole output rows).
template <int O, int V>
inline void tile_fma_step_at(const float* src, const int64_t* off, const float* w, Packet (&acc)[O][V]) {
  using namespace Eigen::internal;
  Packet x[V];
  for (int v = 0; v < V; ++v) x[v] = ploadu<Packet>(src + off[v]);
  for (int o = 0; o < O; ++o) {
    const Packet wv = pset1<Packet>(w[o]);
    for (int v = 0; v < V; ++v) acc[o][v] = pmadd(wv, x[v], acc[o][v]);
  }
}

}  // namespace kern
}  // namespace mmism
