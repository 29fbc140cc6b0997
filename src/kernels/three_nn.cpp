#include "src/kernels/three_nn.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::kLanes;
using pointops::round_up;
using pointops::sq_dist;

struct Top3 {
  float d[3];
  int32_t i[3];
  void init() {
    d[0] = d[1] = d[2] = std::numeric_limits<float>::infinity();
    i[0] = i[1] = i[2] = 0;
  }
  void push(float v, int32_t k) {
    if (v < d[0]) {
      d[2] = d[1], i[2] = i[1];
      d[1] = d[0], i[1] = i[0];
      d[0] = v, i[0] = k;
    } else if (v < d[1]) {
      d[2] = d[1], i[2] = i[1];
      d[1] = v, i[1] = k;
    } else if (v < d[2]) {
      d[2] = v, i[2] = k;
    }
  }
};

}  // namespace

size_t three_nn_scratch_floats(int m) { return size_t(3) * round_up(std::max(m, 1), kLanes) + 16; }

void three_nn_prepare(const float* known, int ks, int m, float* scratch) {
  const int mp = round_up(m, kLanes);
  float* base = pointops::align64(scratch);
  float *X = base, *Y = X + mp, *Z = Y + mp;
  for (int k = 0; k < m; ++k) {
    const float* p = known + int64_t(k) * ks;
    X[k] = p[0], Y[k] = p[1], Z[k] = p[2];
  }
  // Padding at infinity: d2 = inf never passes the strict '<'.
  for (int k = m; k < mp; ++k) X[k] = Y[k] = Z[k] = std::numeric_limits<float>::infinity();
}

void three_nn_rows(const float* unknown, int us, int j0, int j1, int m, const float* scratch,
                   int32_t* idx, float* dist) {
  const int mp = round_up(m, kLanes);
  const float* base = pointops::align64(scratch);
  const float *X = base, *Y = X + mp, *Z = Y + mp;
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const Packet vbit = pointops::lane_bits();
  for (int j = j0; j < j1; ++j) {
    const float* u = unknown + int64_t(j) * us;
    const float ux = u[0], uy = u[1], uz = u[2];
    Top3 t;
    t.init();
    const Packet vx = pset1<Packet>(ux), vy = pset1<Packet>(uy), vz = pset1<Packet>(uz);
    alignas(64) float d[kP];
    for (int k = 0; k < mp; k += kP) {
      const Packet s = pointops::sq_norm_p(psub(vx, pload<Packet>(X + k)), psub(vy, pload<Packet>(Y + k)),
                                           psub(vz, pload<Packet>(Z + k)));
      // Only the lanes below the current third distance can enter (push rejects the others
      // anyway), in ascending lane order = ascending indices.
      uint32_t mask = uint32_t(predux(pand(pcmp_lt(s, pset1<Packet>(t.d[2])), vbit)));
      if (!mask) continue;
      pstore(d, s);
      for (; mask; mask &= mask - 1) {
        const int l = __builtin_ctz(mask);
        t.push(d[l], k + l);
      }
    }
    for (int q = 0; q < 3; ++q) {
      idx[j * 3 + q] = t.i[q];
      dist[j * 3 + q] = std::sqrt(t.d[q]);
    }
  }
}

void three_nn(const float* unknown, int us, int n, const float* known, int ks, int m, int32_t* idx,
              float* dist, float* scratch, int threads) {
  three_nn_prepare(known, ks, m, scratch);
  const int nt = (threads > 1 && int64_t(n) * m >= (1 << 16)) ? threads : 1;
  kern::parallel(nt, [&](int t, int team) {  // no omp pragma: one-thread regions allocate
    const int per = (n + team - 1) / team;
    three_nn_rows(unknown, us, std::min(n, t * per), std::min(n, (t + 1) * per), m, scratch, idx, dist);
  });
}

void three_nn_naive(const float* unknown, int us, int n, const float* known, int ks, int m,
                    int32_t* idx, float* dist) {
  for (int j = 0; j < n; ++j) {
    const float* u = unknown + int64_t(j) * us;
    Top3 t;
    t.init();
    for (int k = 0; k < m; ++k) {
      const float* p = known + int64_t(k) * ks;
      t.push(sq_dist(u[0], u[1], u[2], p[0], p[1], p[2]), k);
    }
    for (int q = 0; q < 3; ++q) {
      idx[j * 3 + q] = t.i[q];
      dist[j * 3 + q] = std::sqrt(t.d[q]);
    }
  }
}

void interpolation_weights(const float* dist, int n, float* weight) {
  for (int j = 0; j < n; ++j) {
    float r[3];
    for (int q = 0; q < 3; ++q) r[q] = 1.0f / (dist[j * 3 + q] + 1e-8f);
    float norm = r[0] + r[1];
    norm = norm + r[2];
    for (int q = 0; q < 3; ++q) weight[j * 3 + q] = r[q] / norm;
  }
}

void three_interpolate(const float* feat, int64_t ldf, int C, const int32_t* idx,
                       const float* weight, int n, float* out, int64_t ldo, int threads) {
  const int nt = (threads > 1 && int64_t(n) * C >= (1 << 16)) ? threads : 1;
  kern::parallel_for(nt, n, [&](int64_t jj) {  // no omp pragma: one-thread regions allocate
    const int j = int(jj);
    const float* f0 = feat + idx[j * 3 + 0] * ldf;
    const float* f1 = feat + idx[j * 3 + 1] * ldf;
    const float* f2 = feat + idx[j * 3 + 2] * ldf;
    const float w0 = weight[j * 3 + 0], w1 = weight[j * 3 + 1], w2 = weight[j * 3 + 2];
    float* o = out + j * ldo;
    for (int c = 0; c < C; ++c) {
      float s = f0[c] * w0;
      s = s + f1[c] * w1;
      o[c] = s + f2[c] * w2;
    }
  });
}

}  // namespace mmism
