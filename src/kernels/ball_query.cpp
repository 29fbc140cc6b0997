#include "src/kernels/ball_query.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::sq_dist;

// A cell or a run of cells is left out only when it lies farther than r * kReachMargin: far
// beyond the float rounding of d2 < r2 (relative 1e-6), so no point it holds can be a hit.
constexpr double kReachMargin = 1.001;
// Cap on the grid size; a larger scene gets larger cells (still exact, just more candidates).
constexpr int64_t kMaxCells = 1 << 17;

// Distance along one axis from c to the slab [a, a + h] (0 inside).
inline double gap(double c, double a, double h) { return c < a ? a - c : std::max(c - (a + h), 0.0); }

// floor((c - lo) * inv_h) clamped to [-1, dims] before the conversion (any finite c).
inline int cell_coord(double c, double lo, double inv_h, int dims) {
  return int(std::min(std::max(std::floor((c - lo) * inv_h), -1.0), double(dims)));
}

}  // namespace

void BallQueryGrid::reserve(int max_points, int /*max_nsample: no per-nsample scratch*/, int max_threads) {
  max_points_ = std::max(max_points, 1);
  max_threads_ = std::max(1, max_threads);
  start_.assign(kMaxCells + 1, 0);
  cell_of_.assign(max_points_, 0);
  order_.assign(max_points_ + 16, 0);
  sx_.assign(max_points_ + 16, 0.f);
  sy_.assign(max_points_ + 16, 0.f);
  sz_.assign(max_points_ + 16, 0.f);
  bits_.assign(size_t(max_threads_) * words(), 0);
}

void BallQueryGrid::build(const float* xyz, int stride, int n, float radius) {
  if (n > max_points_ || max_threads_ == 0) reserve(n, 0, max_threads_);  // unplanned: grows
  n_ = n;
  r2_ = radius * radius;
  reach_ = std::fabs(double(radius)) * kReachMargin;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  int finite = 0;
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
    ++finite;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(p[k]));
      hi[k] = std::max(hi[k], double(p[k]));
    }
  }
  if (finite == 0 || !(r2_ > 0)) {  // no point can be a hit (d2 < r2 with r2 0 or NaN): rows of 0
    ncell_ = 0;
    for (int i = 0; i < n; ++i) cell_of_[i] = -1;
    return;
  }
  double h = std::max(reach_, 1e-6);
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  if (extent / h > 1e6) h = extent / 1e6;  // keeps the cell counts below int overflow
  int64_t dims[3];
  for (;;) {
    int64_t total = 1;
    for (int k = 0; k < 3; ++k) {
      dims[k] = int64_t(std::floor((hi[k] - lo[k]) / h)) + 1;
      total *= dims[k];
      if (total > kMaxCells) break;
    }
    if (total <= kMaxCells) break;
    h *= 1.25;
  }
  nx_ = int(dims[0]);
  ny_ = int(dims[1]);
  nz_ = int(dims[2]);
  ncell_ = nx_ * ny_ * nz_;
  h_ = h;
  inv_h_ = 1.0 / h;
  for (int k = 0; k < 3; ++k) lo_[k] = lo[k];
  std::fill(start_.begin(), start_.begin() + ncell_ + 1, 0);
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) {
      cell_of_[i] = -1;
      continue;
    }
    int c[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = int(std::floor((double(p[k]) - lo_[k]) * inv_h_));
      c[k] = std::min(std::max(c[k], 0), int(dims[k]) - 1);
    }
    const int cell = (c[2] * ny_ + c[1]) * nx_ + c[0];
    cell_of_[i] = cell;
    ++start_[cell + 1];
  }
  for (int c = 0; c < ncell_; ++c) start_[c + 1] += start_[c];
  // Placement with start_ as a moving cursor (index order inside each cell).
  for (int i = 0; i < n; ++i) {
    const int cell = cell_of_[i];
    if (cell < 0) continue;
    const int pos = start_[cell]++;
    const float* p = xyz + int64_t(i) * stride;
    order_[pos] = i;
    sx_[pos] = p[0];
    sy_[pos] = p[1];
    sz_[pos] = p[2];
  }
  // Cursors now sit at the ends: shift back.
  for (int c = ncell_; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
}

void BallQueryGrid::query_one(float cx, float cy, float cz, int nsample, int32_t* row,
                              uint64_t* bits) const {
  if (!(std::isfinite(cx) && std::isfinite(cy) && std::isfinite(cz)) || ncell_ == 0) {
    std::fill(row, row + nsample, 0);
    return;
  }
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const double cc[3] = {double(cx), double(cy), double(cz)};
  const double R = reach_, R2 = R * R;
  const int dims[3] = {nx_, ny_, nz_};
  int lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::max(0, cell_coord(cc[k] - R, lo_[k], inv_h_, dims[k]));
    hi[k] = std::min(dims[k] - 1, cell_coord(cc[k] + R, lo_[k], inv_h_, dims[k]));
  }
  const Packet vcx = pset1<Packet>(cx), vcy = pset1<Packet>(cy), vcz = pset1<Packet>(cz);
  const Packet vr2 = pset1<Packet>(r2_);
  const Packet vbit = pointops::lane_bits();
  int id_lo = INT_MAX, id_hi = -1;
  for (int iz = lo[2]; iz <= hi[2]; ++iz) {
    const double gz = gap(cc[2], lo_[2] + iz * h_, h_);
    for (int iy = lo[1]; iy <= hi[1]; ++iy) {
      const double gy = gap(cc[1], lo_[1] + iy * h_, h_);
      const double e = gz * gz + gy * gy;
      if (e > R2) continue;
      // The x-run of this row within reach: |x - cx| <= sqrt(R2 - e).
      const double w = std::sqrt(R2 - e);
      const int x0 = std::max(lo[0], cell_coord(cc[0] - w, lo_[0], inv_h_, dims[0]));
      const int x1 = std::min(hi[0], cell_coord(cc[0] + w, lo_[0], inv_h_, dims[0]));
      if (x1 < x0) continue;
      const int base = (iz * ny_ + iy) * nx_;
      const int s = start_[base + x0], end = start_[base + x1 + 1];
      // A packet of candidates at a time (the arrays carry 16 floats of padding; lanes past
      // `end` are masked off), then the bits of its hits.
      for (int k = s; k < end; k += kP) {
        const Packet d = pointops::sq_norm_p(psub(vcx, ploadu<Packet>(sx_.data() + k)),
                                             psub(vcy, ploadu<Packet>(sy_.data() + k)),
                                             psub(vcz, ploadu<Packet>(sz_.data() + k)));
        uint32_t mask = uint32_t(predux(pand(pcmp_lt(d, vr2), vbit)));
        if (end - k < kP) mask &= (1u << (end - k)) - 1;
        for (; mask; mask &= mask - 1) {
          const int id = order_[k + __builtin_ctz(mask)];
          bits[id >> 6] |= uint64_t(1) << (id & 63);
          id_lo = std::min(id_lo, id);
          id_hi = std::max(id_hi, id);
        }
      }
    }
  }
  // The hits upwards from the lowest index; every word touched is cleared for the next query.
  int cnt = 0;
  if (id_hi >= 0) {
    const int w0 = id_lo >> 6, w1 = id_hi >> 6;
    int w = w0;
    for (; w <= w1 && cnt < nsample; ++w) {
      for (uint64_t b = bits[w]; b && cnt < nsample; b &= b - 1) row[cnt++] = w * 64 + __builtin_ctzll(b);
      bits[w] = 0;
    }
    std::fill(bits + w, bits + w1 + 1, uint64_t(0));
  }
  std::fill(row + cnt, row + nsample, cnt > 0 ? row[0] : 0);
}

void BallQueryGrid::query(const float* centres, int cstride, int m, int nsample, int32_t* idx,
                          int threads) {
  const int nt = std::max(1, std::min(threads, max_threads_));
  if (nt <= 1 || m < 64) {  // no omp region at all: a one-thread region makes libgomp allocate
    query_range(centres, cstride, 0, m, nsample, idx, 0);
    return;
  }
  kern::parallel_for_dynamic(nt, m, 32, [&](int64_t j, int t) {
    query_range(centres, cstride, int(j), int(j) + 1, nsample, idx, t);
  });
}

void BallQueryGrid::query_range(const float* centres, int cstride, int j0, int j1, int nsample,
                                int32_t* idx, int tid) const {
  uint64_t* bits = bits_.data() + size_t(tid) * words();
  for (int j = j0; j < j1; ++j) {
    const float* c = centres + int64_t(j) * cstride;
    query_one(c[0], c[1], c[2], nsample, idx + int64_t(j) * nsample, bits);
  }
}

void ball_query_naive(const float* xyz, int stride, int n, const float* centres, int cstride, int m,
                      float radius, int nsample, int32_t* idx) {
  const float r2 = radius * radius;
  for (int j = 0; j < m; ++j) {
    const float* c = centres + int64_t(j) * cstride;
    int32_t* row = idx + int64_t(j) * nsample;
    int cnt = 0;
    for (int k = 0; k < n && cnt < nsample; ++k) {
      const float* p = xyz + int64_t(k) * stride;
      if (sq_dist(c[0], c[1], c[2], p[0], p[1], p[2]) < r2) {
        if (cnt == 0) std::fill(row, row + nsample, k);
        row[cnt++] = k;
      }
    }
    if (cnt == 0) std::fill(row, row + nsample, 0);
  }
}

}  // namespace mmism
