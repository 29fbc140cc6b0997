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

namespace {

using pointops::Packet;
constexpr int kP = pointops::kPacket;

// Per lane, the three smallest d2 of the lane's points so far with their indices: Top3::push
// on every lane at once (the same strict '<', so a later equal distance stays behind), as
// selects instead of branches. The lanes' indices are floats (exact below 2^24 points).
struct LaneTop3 {
  Packet d0, d1, d2, i0, i1, i2;
  void init() {
    using namespace Eigen::internal;
    d0 = d1 = d2 = pset1<Packet>(std::numeric_limits<float>::infinity());
    i0 = i1 = i2 = pset1<Packet>(0.f);
  }
  void push(const Packet& s, const Packet& idx) {
    using namespace Eigen::internal;
    const Packet c0 = pcmp_lt(s, d0), c1 = pcmp_lt(s, d1), c2 = pcmp_lt(s, d2);
    d2 = pselect(c1, d1, pselect(c2, s, d2));
    i2 = pselect(c1, i1, pselect(c2, idx, i2));
    d1 = pselect(c0, d0, pselect(c1, s, d1));
    i1 = pselect(c0, i0, pselect(c1, idx, i1));
    d0 = pselect(c0, s, d0);
    i0 = pselect(c0, idx, i0);
  }
  // The three smallest (d2, index) over all lanes, in that order. Each lane holds its own
  // three smallest in (d2, index) order, so these are among them; scanning the known points
  // in index order with strict '<' keeps exactly the three smallest by (d2, index) too.
  void merge(int32_t* idx, float* dist) const {
    using namespace Eigen::internal;
    alignas(64) float d[3][kP], i[3][kP];
    pstore(d[0], d0), pstore(d[1], d1), pstore(d[2], d2);
    pstore(i[0], i0), pstore(i[1], i1), pstore(i[2], i2);
    Top3 t;
    t.init();
    const float inf = std::numeric_limits<float>::infinity();
    for (int l = 0; l < kP; ++l)  // a lane's list is sorted: stop at the first that cannot enter
      for (int q = 0; q < 3 && d[q][l] < inf && d[q][l] <= t.d[2]; ++q) push_lex(t, d[q][l], int32_t(i[q][l]));
    for (int q = 0; q < 3; ++q) {
      idx[q] = t.i[q];
      dist[q] = std::sqrt(t.d[q]);
    }
  }
  // Top3::push ordered by (d2, index): an equal distance with a lower index goes first.
  static void push_lex(Top3& t, float v, int32_t k) {
    auto before = [&](int q) { return v < t.d[q] || (v == t.d[q] && k < t.i[q]); };
    if (before(0)) {
      t.d[2] = t.d[1], t.i[2] = t.i[1];
      t.d[1] = t.d[0], t.i[1] = t.i[0];
      t.d[0] = v, t.i[0] = k;
    } else if (before(1)) {
      t.d[2] = t.d[1], t.i[2] = t.i[1];
      t.d[1] = v, t.i[1] = k;
    } else if (before(2)) {
      t.d[2] = v, t.i[2] = k;
    }
  }
};

}  // namespace

void three_nn_rows(const float* unknown, int us, int j0, int j1, int m, const float* scratch,
                   int32_t* idx, float* dist) {
  const int mp = round_up(m, kLanes);
  const float* base = pointops::align64(scratch);
  const float *X = base, *Y = X + mp, *Z = Y + mp;
  using namespace Eigen::internal;
  if (m >= pointops::kMaxPacketIndex) {  // lane indices would not be exact floats: plain scan
    for (int j = j0; j < j1; ++j) {
      const float* u = unknown + int64_t(j) * us;
      Top3 t;
      t.init();
      for (int k = 0; k < m; ++k) t.push(sq_dist(u[0], u[1], u[2], X[k], Y[k], Z[k]), k);
      for (int q = 0; q < 3; ++q) idx[j * 3 + q] = t.i[q], dist[j * 3 + q] = std::sqrt(t.d[q]);
    }
    return;
  }
  const Packet step = pset1<Packet>(float(kP));
  // Two unknown points per pass over the known ones: their update chains interleave and share
  // the loads.
  int j = j0;
  for (; j + 1 < j1; j += 2) {
    const float* u = unknown + int64_t(j) * us;
    const float* w = u + us;
    const Packet ux = pset1<Packet>(u[0]), uy = pset1<Packet>(u[1]), uz = pset1<Packet>(u[2]);
    const Packet wx = pset1<Packet>(w[0]), wy = pset1<Packet>(w[1]), wz = pset1<Packet>(w[2]);
    LaneTop3 a, b;
    a.init(), b.init();
    Packet k_idx = pointops::lane_indices(0);
    for (int k = 0; k < mp; k += kP) {
      const Packet x = pload<Packet>(X + k), y = pload<Packet>(Y + k), z = pload<Packet>(Z + k);
      a.push(pointops::sq_norm_p(psub(ux, x), psub(uy, y), psub(uz, z)), k_idx);
      b.push(pointops::sq_norm_p(psub(wx, x), psub(wy, y), psub(wz, z)), k_idx);
      k_idx = padd(k_idx, step);
    }
    a.merge(idx + j * 3, dist + j * 3);
    b.merge(idx + (j + 1) * 3, dist + (j + 1) * 3);
  }
  for (; j < j1; ++j) {
    const float* u = unknown + int64_t(j) * us;
    const Packet ux = pset1<Packet>(u[0]), uy = pset1<Packet>(u[1]), uz = pset1<Packet>(u[2]);
    LaneTop3 a;
    a.init();
    Packet k_idx = pointops::lane_indices(0);
    for (int k = 0; k < mp; k += kP) {
      a.push(pointops::sq_norm_p(psub(ux, pload<Packet>(X + k)), psub(uy, pload<Packet>(Y + k)),
                                 psub(uz, pload<Packet>(Z + k))),
             k_idx);
      k_idx = padd(k_idx, step);
    }
    a.merge(idx + j * 3, dist + j * 3);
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
