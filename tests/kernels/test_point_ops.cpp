// Point ops of the 3D branch against their plain oracles (same semantics, docs/model.md §8.5)
// on random and crafted point sets: FPS, ball query (grid vs full scan), three-NN, the point MLP,
// the SA layer-1 row and the semantic sampler's bilinear gather (§8.6). Kernels only: it also
// runs for ARM64 under qemu (tools/cross-arm64).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <limits>
#include <random>
#include <vector>

#include "src/kernels/ball_query.h"
#include "src/kernels/bilinear_gather.h"
#include "src/kernels/fps.h"
#include "src/kernels/fps_grid.h"
#include "src/kernels/point_linear.h"
#include "src/kernels/three_nn.h"
#include "src/kernels/xyz_linear_relu.h"

namespace mmism {
namespace {

std::vector<float> random_points(int n, unsigned seed, float lo = -3.f, float hi = 3.f, int stride = 3) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> p(size_t(n) * stride, 0.f);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < stride; ++k) p[size_t(i) * stride + k] = u(g);
  return p;
}

std::vector<int32_t> fps(const std::vector<float>& p, int stride, int npoint, int threads) {
  const int n = int(p.size() / stride);
  std::vector<float> scratch(fps_scratch_floats(n, threads));
  std::vector<int32_t> out(npoint, -1);
  furthest_point_sample(p.data(), stride, n, npoint, out.data(), scratch.data(), threads);
  return out;
}

std::vector<int32_t> fps_grid(const std::vector<float>& p, int stride, int npoint) {
  FpsGrid g;
  g.reserve(int(p.size() / stride));
  std::vector<int32_t> out(npoint, -1);
  g.run(p.data(), stride, int(p.size() / stride), npoint, out.data());
  return out;
}

std::vector<int32_t> fps_naive(const std::vector<float>& p, int stride, int npoint) {
  std::vector<int32_t> out(npoint, -1);
  furthest_point_sample_naive(p.data(), stride, int(p.size() / stride), npoint, out.data());
  return out;
}

TEST(Fps, MatchesNaiveOnRandomSets) {
  for (int n : {1, 5, 17, 100, 1000, 9000, 20000}) {
    auto p = random_points(n, 11 + n);
    const int np = std::min(n * 2, 512);
    const auto ref = fps_naive(p, 3, np);
    EXPECT_EQ(fps(p, 3, np, 1), ref) << "n=" << n;
    EXPECT_EQ(fps(p, 3, np, 2), ref) << "n=" << n << " 2 threads";
    EXPECT_EQ(fps_grid(p, 3, np), ref) << "n=" << n << " grid";
  }
  // Clustered points (surfaces of a room-like scene): most cells are skipped late on.
  std::mt19937 g(77);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> room;
  for (int i = 0; i < 20000; ++i) {
    const int face = i % 3;
    const float a = 4 * u(g), b = 3 * u(g);
    if (face == 0) room.insert(room.end(), {a - 2, b + 0.5f, 0.f});
    if (face == 1) room.insert(room.end(), {a - 2, 3.5f, b});
    if (face == 2) room.insert(room.end(), {-2.f, a, b * 0.8f});
  }
  EXPECT_EQ(fps_grid(room, 3, 2048), fps_naive(room, 3, 2048));
}

TEST(Fps, StridedInputAndQuantisedTies) {
  // Coordinates on a coarse lattice: many exactly equal distances, ties -> lowest index.
  std::mt19937 g(5);
  std::uniform_int_distribution<int> q(-4, 4);
  const int n = 12000, stride = 7;
  std::vector<float> p(size_t(n) * stride, 0.5f);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) p[size_t(i) * stride + k] = 0.25f * q(g);
  const auto ref = fps_naive(p, stride, 700);
  EXPECT_EQ(fps(p, stride, 700, 1), ref);
  EXPECT_EQ(fps(p, stride, 700, 2), ref);
  EXPECT_EQ(fps_grid(p, stride, 700), ref);
}

TEST(Fps, OriginPointsAreSkipped) {
  auto p = random_points(3000, 3);
  // Points at / near the origin: magnitude <= 1e-3 in double is skipped; float(1e-3)
  // itself (slightly above 1e-3 in double) is not.
  for (int i = 1; i < 3000; i += 3) p[i * 3] = p[i * 3 + 1] = p[i * 3 + 2] = 0.f;
  p[2 * 3 + 0] = std::sqrt(1e-3f);  // x*x rounds near 1e-3
  p[2 * 3 + 1] = p[2 * 3 + 2] = 0.f;
  const auto ref = fps_naive(p, 3, 1500);
  const auto got = fps(p, 3, 1500, 2);
  EXPECT_EQ(got, ref);
  EXPECT_EQ(fps_grid(p, 3, 1500), ref);
  for (size_t j = 1; j < got.size(); ++j) EXPECT_NE(got[j] % 3, 1) << "origin point selected at " << j;
}

TEST(Fps, AllPointsSkippedOrDuplicate) {
  std::vector<float> zeros(3 * 500, 0.f);
  EXPECT_EQ(fps(zeros, 3, 64, 1), std::vector<int32_t>(64, 0));
  EXPECT_EQ(fps_grid(zeros, 3, 64), std::vector<int32_t>(64, 0));
  // All duplicates of one point: after the first pick every value is 0 -> argmax 0.
  std::vector<float> dup(3 * 9000);
  for (int i = 0; i < 9000; ++i) dup[i * 3] = 1.f, dup[i * 3 + 1] = 2.f, dup[i * 3 + 2] = 3.f;
  EXPECT_EQ(fps(dup, 3, 100, 2), fps_naive(dup, 3, 100));
  EXPECT_EQ(fps(dup, 3, 100, 2), std::vector<int32_t>(100, 0));
  EXPECT_EQ(fps_grid(dup, 3, 100), std::vector<int32_t>(100, 0));
  // Point 0 at the origin and the rest duplicates: D's rule picks the first active point.
  dup[0] = dup[1] = dup[2] = 0.f;
  EXPECT_EQ(fps(dup, 3, 10, 2), fps_naive(dup, 3, 10));
  EXPECT_EQ(fps_grid(dup, 3, 10), fps_naive(dup, 3, 10));
}

std::vector<int32_t> ball_grid(const std::vector<float>& pts, int stride, const std::vector<float>& ctr,
                               float r, int ns, int threads) {
  const int n = int(pts.size() / stride), m = int(ctr.size() / 3);
  BallQueryGrid g;
  g.reserve(n, ns, 2);
  g.build(pts.data(), stride, n, r);
  std::vector<int32_t> idx(size_t(m) * ns, -1);
  g.query(ctr.data(), 3, m, ns, idx.data(), threads);
  return idx;
}

std::vector<int32_t> ball_ref(const std::vector<float>& pts, int stride, const std::vector<float>& ctr,
                              float r, int ns) {
  const int n = int(pts.size() / stride), m = int(ctr.size() / 3);
  std::vector<int32_t> idx(size_t(m) * ns, -1);
  ball_query_naive(pts.data(), stride, n, ctr.data(), 3, m, r, ns, idx.data());
  return idx;
}

TEST(BallQuery, GridEqualsFullScan) {
  for (float r : {0.05f, 0.2f, 0.4f, 1.2f, 5.f}) {
    for (int ns : {8, 16, 64}) {
      auto pts = random_points(20000, 7, -2.f, 2.f, 4);
      std::vector<float> ctr;
      for (int j = 0; j < 300; ++j)
        for (int k = 0; k < 3; ++k) ctr.push_back(pts[size_t(j * 61) * 4 + k]);
      ctr.insert(ctr.end(), {9.f, 9.f, 9.f, -2.5f, 0.f, 0.f});  // outside the points' bounds
      EXPECT_EQ(ball_grid(pts, 4, ctr, r, ns, 2), ball_ref(pts, 4, ctr, r, ns)) << "r=" << r << " ns=" << ns;
    }
  }
}

TEST(BallQuery, CraftedSets) {
  // Everything inside one ball: the first nsample indices.
  auto tight = random_points(5000, 9, -0.01f, 0.01f);
  std::vector<float> c = {0.f, 0.f, 0.f, 0.005f, 0.f, 0.f};
  auto got = ball_grid(tight, 3, c, 0.2f, 64, 1);
  EXPECT_EQ(got, ball_ref(tight, 3, c, 0.2f, 64));
  for (int s = 0; s < 64; ++s) EXPECT_EQ(got[s], s);
  // Duplicates everywhere, points exactly on the radius (d2 == r2 is rejected), and points
  // on a lattice aligned with the cell boundaries.
  std::vector<float> lat;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      for (int k = 0; k < 6; ++k) lat.insert(lat.end(), {0.2f * i, 0.2f * j, 0.2f * (k % 3)});
  std::vector<float> cl;
  for (int j = 0; j < 200; ++j) cl.insert(cl.end(), {lat[j * 27 * 3], lat[j * 27 * 3 + 1], lat[j * 27 * 3 + 2]});
  EXPECT_EQ(ball_grid(lat, 3, cl, 0.2f, 16, 2), ball_ref(lat, 3, cl, 0.2f, 16));
  EXPECT_EQ(ball_grid(lat, 3, cl, 0.4f, 32, 2), ball_ref(lat, 3, cl, 0.4f, 32));
  // No hit at all -> all zeros; NaN centre and NaN / inf points never match.
  std::vector<float> far = {100.f, 100.f, 100.f, NAN, 0.f, 0.f};
  auto none = ball_grid(tight, 3, far, 0.2f, 16, 1);
  EXPECT_EQ(none, std::vector<int32_t>(32, 0));
  auto bad = tight;
  bad[0] = NAN;
  bad[4] = INFINITY;
  EXPECT_EQ(ball_grid(bad, 3, c, 0.2f, 64, 1), ball_ref(bad, 3, c, 0.2f, 64));
  // A single point.
  std::vector<float> one = {0.1f, 0.f, 0.f};
  EXPECT_EQ(ball_grid(one, 3, c, 0.2f, 8, 1), ball_ref(one, 3, c, 0.2f, 8));
}

// A depth-image-like surface in raster order (the SA1 input): balls hold more hits than
// nsample, so the first nsample in index order come from a few image rows of many cells.
TEST(BallQuery, SurfaceInRasterOrder) {
  std::vector<float> pts;
  for (int v = 0; v < 96; ++v)
    for (int u = 0; u < 128; ++u) {
      const float d = 1.f + 2.f * float(v) / 96 + 0.2f * std::sin(u / 9.f);
      pts.insert(pts.end(), {(u - 64) * d / 100.f, d, (48 - v) * d / 100.f});
    }
  std::vector<float> ctr;
  for (int j = 0; j < 400; ++j)
    for (int k = 0; k < 3; ++k) ctr.push_back(pts[size_t(j * 29) * 3 + k] + 0.01f * float(k + 1));
  for (float r : {0.1f, 0.2f, 0.4f})
    for (int ns : {8, 64})
      EXPECT_EQ(ball_grid(pts, 3, ctr, r, ns, 2), ball_ref(pts, 3, ctr, r, ns)) << "r=" << r << " ns=" << ns;
}

TEST(BallQuery, HugeExtentStillExact) {
  auto pts = random_points(4000, 21, -1.f, 1.f);
  pts[0] = 1e7f;  // one far point forces coarser cells
  pts[5] = -3e6f;
  std::vector<float> ctr(pts.begin() + 30, pts.begin() + 30 + 3 * 100);
  EXPECT_EQ(ball_grid(pts, 3, ctr, 0.2f, 16, 2), ball_ref(pts, 3, ctr, 0.2f, 16));
}

TEST(ThreeNN, MatchesNaiveWithTies) {
  std::mt19937 g(4);
  std::uniform_int_distribution<int> q(-3, 3);
  // Odd unknown counts take the one-point tail after the pairs; a threads' split too.
  for (int n : {1, 7, 1023, 1024})
  for (int m : {1, 2, 3, 4, 37, 512}) {
    std::vector<float> known(size_t(m) * 3), unk(3 * size_t(n));
    for (auto& v : known) v = 0.5f * q(g);
    for (auto& v : unk) v = 0.5f * q(g);
    std::vector<int32_t> i1(3 * n), i2(3 * n);
    std::vector<float> d1(3 * n), d2(3 * n), scratch(three_nn_scratch_floats(m));
    three_nn(unk.data(), 3, n, known.data(), 3, m, i1.data(), d1.data(), scratch.data(), 2);
    three_nn_naive(unk.data(), 3, n, known.data(), 3, m, i2.data(), d2.data());
    EXPECT_EQ(i1, i2) << "n=" << n << " m=" << m;
    for (size_t k = 0; k < d1.size(); ++k)
      EXPECT_TRUE(d1[k] == d2[k] || (std::isinf(d1[k]) && std::isinf(d2[k]))) << k;
    if (m < 3)
      for (int j = 0; j < n; ++j) {
        EXPECT_TRUE(std::isinf(d1[j * 3 + 2]));
        EXPECT_EQ(i1[j * 3 + 2], 0);
      }
  }
}

TEST(ThreeNN, NonFiniteKnownPointsNeverEnter) {
  // NaN and infinite distances fail the strict '<' in the oracle: the lanes must agree.
  std::vector<float> known = {0, 0, 0, NAN, 0, 0, INFINITY, 1, 1, 1, 1, 1, 2, 2, 2};
  const std::vector<float> unk = {0.1f, 0.1f, 0.1f, 5, 5, 5, INFINITY, 0, 0};
  const int m = 5, n = 3;
  std::vector<int32_t> i1(3 * n), i2(3 * n);
  std::vector<float> d1(3 * n), d2(3 * n), scratch(three_nn_scratch_floats(m));
  three_nn(unk.data(), 3, n, known.data(), 3, m, i1.data(), d1.data(), scratch.data(), 1);
  three_nn_naive(unk.data(), 3, n, known.data(), 3, m, i2.data(), d2.data());
  EXPECT_EQ(i1, i2);
  for (size_t k = 0; k < d1.size(); ++k)
    EXPECT_TRUE(d1[k] == d2[k] || (std::isinf(d1[k]) && std::isinf(d2[k]))) << k;
}

TEST(PointLinear, MatchesPlainProductAndPools) {
  std::mt19937 g(8);
  std::normal_distribution<float> nd(0.f, 1.f);
  for (int in : {3, 7, 64, 131}) {
    for (int out : {16, 64, 114, 259}) {
      const int rows = 64 + 5;
      std::vector<float> w(size_t(in) * out), b(out), x(size_t(rows) * (in + 1));
      for (auto& v : w) v = nd(g);
      for (auto& v : b) v = nd(g);
      for (auto& v : x) v = nd(g);
      for (bool relu : {false, true}) {
        PointLinear L(in, out, w, b, relu);
        const int ldy = L.out_padded() + 3;
        std::vector<float> y(size_t(rows) * ldy, NAN);
        L.run(x.data(), in + 1, rows, y.data(), ldy);
        double maxerr = 0, maxref = 1;
        for (int r = 0; r < rows; ++r)
          for (int o = 0; o < out; ++o) {
            double s = b[o];
            for (int k = 0; k < in; ++k) s += double(x[size_t(r) * (in + 1) + k]) * w[size_t(o) * in + k];
            if (relu) s = std::max(s, 0.0);
            maxerr = std::max(maxerr, std::abs(s - y[size_t(r) * ldy + o]));
            maxref = std::max(maxref, std::abs(s));
          }
        EXPECT_LE(maxerr, 1e-5 * maxref * std::sqrt(double(in))) << in << "->" << out;
        for (int r = 0; r < rows; ++r)
          for (int o = out; o < L.out_padded(); ++o) EXPECT_EQ(y[size_t(r) * ldy + o], 0.f);
        if (relu) {
          std::vector<float> pooled(size_t(4) * L.out_padded(), NAN);
          L.run_maxpool(x.data(), in + 1, 64, 16, pooled.data(), L.out_padded());
          for (int gi = 0; gi < 4; ++gi)
            for (int o = 0; o < out; ++o) {
              float m = 0.f;
              for (int r = gi * 16; r < gi * 16 + 16; ++r) m = std::max(m, y[size_t(r) * ldy + o]);
              EXPECT_EQ(pooled[size_t(gi) * L.out_padded() + o], m);
            }
          for (int gi = 0; gi < 4; ++gi)
            for (int o = out; o < L.out_padded(); ++o) EXPECT_EQ(pooled[size_t(gi) * L.out_padded() + o], 0.f);
        }
      }
    }
  }
}

// How many floats of a and b differ in their bits (a.size() == b.size()).
int floats_differing(const std::vector<float>& a, const std::vector<float>& b) {
  int differ = 0;
  for (size_t i = 0; i < a.size(); ++i) differ += std::memcmp(&a[i], &b[i], sizeof(float)) != 0;
  return differ;
}

// Rows given in two parts (run_concat) give the bits of run() on the concatenated rows: the
// same FMAs in the same order, wherever the split falls (before, inside or after a K chunk,
// at either end) and on the leftover rows after the last 8-row tile.
TEST(PointLinear, ConcatenatedPartsEqualOneMatrixBitForBit) {
  std::mt19937 g(9);
  std::normal_distribution<float> nd(0.f, 1.f);
  for (int in : {7, 64, 131, 300, 512}) {
    for (int out : {16, 114, 259}) {
      const int rows = 64 + 5;
      std::vector<float> w(size_t(in) * out), b(out), x(size_t(rows) * in);
      for (auto& v : w) v = nd(g);
      for (auto& v : b) v = nd(g);
      for (auto& v : x) v = nd(g);
      for (bool relu : {false, true}) {
        PointLinear L(in, out, w, b, relu);
        const int ldy = L.out_padded();
        std::vector<float> ref(size_t(rows) * ldy, NAN);
        L.run(x.data(), in, rows, ref.data(), ldy);
        for (int k1 : {0, 1, in / 2, 128, 256, in - 1, in}) {
          if (k1 > in) continue;
          const int ld1 = k1 + 3, ld2 = in - k1 + 5;  // strides unlike the concatenation's
          std::vector<float> x1(size_t(rows) * ld1, NAN), x2(size_t(rows) * ld2, NAN);
          for (int r = 0; r < rows; ++r)
            for (int k = 0; k < in; ++k)
              (k < k1 ? x1[size_t(r) * ld1 + k] : x2[size_t(r) * ld2 + k - k1]) = x[size_t(r) * in + k];
          std::vector<float> y(size_t(rows) * ldy, NAN);
          L.run_concat(x1.data(), ld1, k1, x2.data(), ld2, rows, y.data(), ldy);
          EXPECT_EQ(floats_differing(y, ref), 0) << in << "->" << out << " split at " << k1 << (relu ? " relu" : "");
        }
      }
    }
  }
  const PointLinear L(4, 16, std::vector<float>(64, 1.f), {}, false);
  float x[4] = {}, y[32];
  EXPECT_THROW(L.run_concat(x, 4, 5, x, 4, 1, y, 32), std::invalid_argument);
  EXPECT_THROW(L.run_concat(x, 4, 2, nullptr, 4, 1, y, 32), std::invalid_argument);
}

// Skipping a tile's all-zero input columns (set_skip_zero_columns) gives the dense layer's bits
// on ReLU-like inputs: columns zero in whole 8-row tiles, scattered zeros and -0s, one tile all
// zero, in every path (tile outer, K chunks with the split anywhere, pooled tiles by owner) and
// at column counts that end inside a packet.
TEST(PointLinear, SkippingZeroColumnsKeepsEveryBit) {
  std::mt19937 g(10);
  std::normal_distribution<float> nd(0.f, 1.f);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const int rows = 64 + 5, tiles = 8;
  for (int in : {7, 64, 128, 131, 300, 512}) {
    std::vector<float> x(size_t(rows) * in);
    for (int r = 0; r < rows; ++r)
      for (int k = 0; k < in; ++k) x[size_t(r) * in + k] = std::max(0.f, nd(g));
    for (int t = 0; t < tiles; ++t)
      for (int k = 0; k < in; ++k) {
        const float p = u(g);
        for (int r = t * 8; r < t * 8 + 8; ++r) {
          float& v = x[size_t(r) * in + k];
          if (t == 3 || p < 0.4f) v = 0.f;       // a zero column of the tile (all of tile 3)
          else if (p < 0.45f) v = -0.f;          // or a column of -0s
          else if (u(g) < 0.3f) v = -0.f;        // or a scattered -0
        }
      }
    for (int out : {16, 114, 256, 259}) {
      std::vector<float> w(size_t(in) * out), b(out);
      for (auto& v : w) v = nd(g);
      for (auto& v : b) v = nd(g);
      for (bool relu : {false, true}) {
        const PointLinear dense(in, out, w, b, relu);
        PointLinear skip(in, out, w, b, relu);
        skip.set_skip_zero_columns(true);
        ASSERT_TRUE(skip.skips_zero_columns());
        const int ldy = dense.out_padded();
        std::vector<float> y0(size_t(rows) * ldy, NAN), y1(size_t(rows) * ldy, NAN);
        dense.run(x.data(), in, rows, y0.data(), ldy);
        skip.run(x.data(), in, rows, y1.data(), ldy);
        EXPECT_EQ(floats_differing(y0, y1), 0) << in << "->" << out << (relu ? " relu" : "");
        for (int k1 : {0, in / 2, 128, in}) {
          if (k1 > in) continue;
          const int ld1 = k1 + 3, ld2 = in - k1 + 5;
          std::vector<float> x1(size_t(rows) * ld1), x2(size_t(rows) * ld2);
          for (int r = 0; r < rows; ++r)
            for (int k = 0; k < in; ++k)
              (k < k1 ? x1[size_t(r) * ld1 + k] : x2[size_t(r) * ld2 + k - k1]) = x[size_t(r) * in + k];
          std::fill(y1.begin(), y1.end(), NAN);
          skip.run_concat(x1.data(), ld1, k1, x2.data(), ld2, rows, y1.data(), ldy);
          EXPECT_EQ(floats_differing(y0, y1), 0) << in << "->" << out << " split at " << k1 << (relu ? " relu" : "");
        }
        if (relu) {
          std::vector<int32_t> owner(tiles);
          for (int t = 0; t < tiles; ++t) owner[t] = t / 2;
          std::vector<float> p0(size_t(tiles / 2) * ldy, 0.f), p1(p0);
          dense.run_maxpool_tiles(x.data(), in, tiles, owner.data(), p0.data(), ldy);
          skip.run_maxpool_tiles(x.data(), in, tiles, owner.data(), p1.data(), ldy);
          EXPECT_EQ(floats_differing(p0, p1), 0) << in << "->" << out << " pooled";
        }
      }
    }
  }
}

// Bit for bit: the same float products and sums in the same order, one column at a time.
TEST(XyzLinearRelu, EqualsOracleBitForBit) {
  std::mt19937 g(9);
  std::normal_distribution<float> nd(0.f, 1.f);
  for (int n : {16, 32, 96}) {
    std::vector<float> w(size_t(3) * n), f(n), b(n);
    for (auto* v : {&w, &f, &b})
      for (auto& x : *v) x = nd(g);
    for (int rep = 0; rep < 20; ++rep) {
      const float gx = nd(g), gy = nd(g), gz = nd(g);
      for (const float* fp : {static_cast<const float*>(nullptr), static_cast<const float*>(f.data())}) {
        std::vector<float> h(n, NAN), ref(n, NAN);
        xyz_linear_relu(gx, gy, gz, w.data(), fp, b.data(), h.data(), n);
        xyz_linear_relu_naive(gx, gy, gz, w.data(), fp, b.data(), ref.data(), n);
        for (int c = 0; c < n; ++c) ASSERT_EQ(h[c], ref[c]) << n << " " << c;
      }
    }
  }
}

// A centre's grouped rows: g = (p - c) / r, then xyz_linear_relu with the feature part read
// from a per-point table or from a table of these rows; both equal the oracle bit for bit.
// Widths of 2 and 4 AVX-512 packets take the register-held weights, 128 columns the loads.
class GroupedLayer1 : public ::testing::TestWithParam<int> {};
INSTANTIATE_TEST_SUITE_P(Widths, GroupedLayer1, ::testing::Values(16, 32, 64, 128));
TEST_P(GroupedLayer1, EqualsOracleFromEitherTable) {
  std::mt19937 g(12);
  std::normal_distribution<float> nd(0.f, 1.f);
  const int npts = 200, n = GetParam(), xs = 5;
  std::vector<float> pts(size_t(npts) * xs), wx(size_t(3) * n), pf(size_t(npts) * n), b(n);
  for (auto* v : {&pts, &wx, &pf, &b})
    for (auto& x : *v) x = nd(g);
  std::vector<int32_t> ids;
  for (int q = 0; q < 37; ++q) ids.push_back((q * 53) % npts);
  std::vector<float> rows(ids.size() * n);  // the per-row table: pf's rows in row order
  for (size_t q = 0; q < ids.size(); ++q) std::copy_n(pf.data() + size_t(ids[q]) * n, n, rows.data() + q * n);
  const float c[3] = {0.3f, -0.2f, 0.1f}, r = 0.4f;
  Layer1Weights w;
  w.w = wx.data(), w.b = b.data(), w.n = n;
  for (int with_f = 0; with_f < 2; ++with_f) {
    std::vector<float> ref(ids.size() * n);
    for (size_t q = 0; q < ids.size(); ++q) {
      const float* p = pts.data() + size_t(ids[q]) * xs;
      xyz_linear_relu_naive((p[0] - c[0]) / r, (p[1] - c[1]) / r, (p[2] - c[2]) / r, wx.data(),
                            with_f ? pf.data() + size_t(ids[q]) * n : nullptr, b.data(), ref.data() + q * n, n);
    }
    for (int by_row = 0; by_row < 1 + with_f; ++by_row) {
      GroupSource src;
      src.xyz = pts.data(), src.xs = xs;
      if (with_f) src.pf = by_row ? rows.data() : pf.data(), src.ldpf = n, src.by_row = by_row;
      std::vector<float> h(ids.size() * n, NAN);
      grouped_layer1(src, w, c, r, ids.data(), int(ids.size()), h.data(), n);
      EXPECT_EQ(h, ref) << "features " << with_f << " by_row " << by_row;
    }
  }
}

TEST(BilinearGather, EqualsOracleBitForBitAtAnyCount) {
  const int C = 5, H = 6, W = 7;
  std::mt19937 g(10);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> planes(size_t(C) * H * W);
  for (auto& v : planes) v = u(g);
  const ConstCHW view(planes.data(), C, H, W);
  std::vector<BilinearTap> taps(37);
  std::uniform_int_distribution<int> px(0, W - 1), py(0, H - 1);
  for (auto& t : taps) {
    const int x0 = px(g), y0 = py(g), x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
    const double ax = u(g), ay = u(g);
    t = {{y0 * W + x0, y0 * W + x1, y1 * W + x0, y1 * W + x1}, {1.0 - ax, ax, 1.0 - ay, ay}};
  }
  const int ld = C + 3;
  for (int n = 0; n <= int(taps.size()); ++n) {
    std::vector<float> out(size_t(n) * ld, -7.f), ref(size_t(n) * ld, -7.f);
    bilinear_gather(view, taps.data(), n, out.data(), ld);
    bilinear_gather_naive(view, taps.data(), n, ref.data(), ld);
    ASSERT_EQ(out, ref) << n;  // the padding columns untouched too
  }
  // With rows: point b into row rows[b] (a permutation), each row as the oracle's.
  std::vector<int32_t> rows(taps.size());
  for (size_t b = 0; b < rows.size(); ++b) rows[b] = int32_t((b * 11) % rows.size());
  {
    const int n = int(taps.size());
    std::vector<float> out(size_t(n) * ld, -7.f), ref(size_t(n) * ld, -7.f);
    bilinear_gather_rows(view, taps.data(), rows.data(), n, out.data(), ld);
    for (int b = 0; b < n; ++b) bilinear_gather_naive(view, &taps[b], 1, ref.data() + int64_t(rows[b]) * ld, ld);
    ASSERT_EQ(out, ref);
  }
  // A hand-computed point: (1-ay)*((1-ax)*P00 + ax*P01) + ay*((1-ax)*P10 + ax*P11).
  const BilinearTap t{{0, 1, W, W + 1}, {0.75, 0.25, 0.5, 0.5}};
  float one = 0.f;
  bilinear_gather(view, &t, 1, &one, 1);
  const double want = 0.5 * (0.75 * double(planes[0]) + 0.25 * double(planes[1])) +
                      0.5 * (0.75 * double(planes[W]) + 0.25 * double(planes[W + 1]));
  EXPECT_EQ(one, float(want));
}

}  // namespace
}  // namespace mmism
