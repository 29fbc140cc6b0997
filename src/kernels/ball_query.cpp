#include "src/kernels/ball_query.h"

#include <algorithm>
#include <climits>
#include <cmath>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::sq_dist;

// Cells are a little larger than r so float rounding of d2 < r2 near the boundary can never
// reach a point two cells away.
constexpr double kCellMargin = 1.001;
// Cap on the grid size; a larger scene gets larger cells (still exact, just more candidates).
constexpr int64_t kMaxCells = 1 << 17;

inline void fill_row(const int32_t* hits, int cnt, int nsample, int32_t* row) {
  if (cnt == 0) {
    std::fill(row, row + nsample, 0);
    return;
  }
  std::copy(hits, hits + cnt, row);
  std::fill(row + cnt, row + nsample, hits[0]);
}

}  // namespace

void BallQueryGrid::reserve(int max_points, int max_nsample, int max_threads) {
  max_nsample_ = max_nsample;
  start_.assign(kMaxCells + 1, 0);
  cell_of_.assign(max_points, 0);
  order_.assign(max_points + 16, 0);
  sx_.assign(max_points + 16, 0.f);
  sy_.assign(max_points + 16, 0.f);
  sz_.assign(max_points + 16, 0.f);
  thread_scratch_.assign(size_t(std::max(1, max_threads)) * (4 * max_nsample + 64), 0);
}

void BallQueryGrid::build(const float* xyz, int stride, int n, float radius) {
  if (n > int(cell_of_.size())) {  // unplanned size: grow (only outside the planned path)
    reserve(n, max_nsample_, int(thread_scratch_.size() / (4 * max_nsample_ + 64)));
  }
  n_ = n;
  radius_ = radius;
  r2_ = radius * radius;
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
  if (finite == 0) {
    nx_ = ny_ = nz_ = 1;
    ncell_ = 1;
    lo_[0] = lo_[1] = lo_[2] = 0;
    inv_h_ = 0;
    start_[0] = start_[1] = 0;
    for (int i = 0; i < n; ++i) cell_of_[i] = -1;
    return;
  }
  double h = std::max(double(radius), 1e-6) * kCellMargin;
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
  // Stable placement (index order inside each cell), using start_ as a moving cursor.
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
                              int32_t* scratch) const {
  int32_t* best = scratch;                  // nsample, sorted hit indices so far
  int32_t* merged = best + nsample;         // nsample
  int32_t* hits = merged + nsample;         // nsample + 16, hits of one cell
  int nbest = 0;
  if (!(std::isfinite(cx) && std::isfinite(cy) && std::isfinite(cz)) || ncell_ == 0 || inv_h_ == 0) {
    fill_row(best, 0, nsample, row);
    return;
  }
  const double cc[3] = {double(cx), double(cy), double(cz)};
  const int dims[3] = {nx_, ny_, nz_};
  int lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    double f = std::floor((cc[k] - lo_[k]) * inv_h_);
    f = std::min(std::max(f, -2.0), double(dims[k]) + 1.0);
    const int c = int(f);
    lo[k] = std::max(c - 1, 0);
    hi[k] = std::min(c + 1, dims[k] - 1);
  }
  int32_t T = INT_MAX;  // hits at or above the current nsample-th hit cannot matter
  const float r2 = r2_;
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const Packet vcx = pset1<Packet>(cx), vcy = pset1<Packet>(cy), vcz = pset1<Packet>(cz);
  const Packet vr2 = pset1<Packet>(r2);
  alignas(64) float d[kP];
  // The non-empty neighbour cells ordered by their lowest point index: the nsample-th hit
  // (T) tightens early, and once a cell starts at or above T every later one does too.
  int cells[27], firsts[27], nc = 0;
  for (int iz = lo[2]; iz <= hi[2]; ++iz)
    for (int iy = lo[1]; iy <= hi[1]; ++iy)
      for (int ix = lo[0]; ix <= hi[0]; ++ix) {
        const int cell = (iz * ny_ + iy) * nx_ + ix;
        if (start_[cell] == start_[cell + 1]) continue;
        int k = nc++;
        const int f = order_[start_[cell]];
        for (; k > 0 && firsts[k - 1] > f; --k) cells[k] = cells[k - 1], firsts[k] = firsts[k - 1];
        cells[k] = cell, firsts[k] = f;
      }
  for (int ci = 0; ci < nc; ++ci) {  // one cell: its points in index order
    const int cell = cells[ci];
    const int s = start_[cell], e = start_[cell + 1];
    if (order_[s] >= T) break;
    int nh = 0;
    // A packet of candidates at a time (the cell arrays carry 16 floats of padding, so the
    // last packet may read past e; those lanes are ignored), then the hits in index order.
    for (int k = s; k < e && nh < nsample; k += kP) {
      const Packet dp = pointops::sq_norm_p(psub(vcx, ploadu<Packet>(sx_.data() + k)),
                                            psub(vcy, ploadu<Packet>(sy_.data() + k)),
                                            psub(vcz, ploadu<Packet>(sz_.data() + k)));
      if (!predux_any(pcmp_lt(dp, vr2))) {
        if (k + kP < e && order_[k + kP] >= T) break;
        continue;
      }
      pstore(d, dp);
      const int cnt = std::min(kP, e - k);
      for (int l = 0; l < cnt && nh < nsample; ++l) {
        const int id = order_[k + l];
        if (id >= T) break;
        if (d[l] < r2) hits[nh++] = id;
      }
      if (k + kP < e && order_[k + kP] >= T) break;
    }
    if (nh == 0) continue;
    // Merge two sorted lists, keep the nsample lowest.
    int a = 0, b = 0, o = 0;
    while (o < nsample && (a < nbest || b < nh)) {
      if (b >= nh || (a < nbest && best[a] < hits[b]))
        merged[o++] = best[a++];
      else
        merged[o++] = hits[b++];
    }
    std::copy(merged, merged + o, best);
    nbest = o;
    if (nbest == nsample) T = best[nsample - 1];
  }
  fill_row(best, nbest, nsample, row);
}

void BallQueryGrid::query(const float* centres, int cstride, int m, int nsample, int32_t* idx,
                          int threads) {
  if (nsample > max_nsample_)
    reserve(int(cell_of_.size()), nsample, int(thread_scratch_.size() / (4 * max_nsample_ + 64)));
  const int per = 4 * max_nsample_ + 64;
  const int nt = std::max(1, std::min(threads, int(thread_scratch_.size() / per)));
  if (nt <= 1 || m < 64) {  // no omp region at all: a one-thread region makes libgomp allocate
    for (int j = 0; j < m; ++j) {
      const float* c = centres + int64_t(j) * cstride;
      query_one(c[0], c[1], c[2], nsample, idx + int64_t(j) * nsample, thread_scratch_.data());
    }
    return;
  }
  kern::parallel_for_dynamic(nt, m, 32, [&](int64_t j, int t) {
    const float* c = centres + j * cstride;
    query_one(c[0], c[1], c[2], nsample, idx + j * nsample, thread_scratch_.data() + size_t(t) * per);
  });
}

int BallQueryGrid::max_threads() const {
  return max_nsample_ > 0 ? int(thread_scratch_.size() / (4 * max_nsample_ + 64)) : 0;
}

void BallQueryGrid::query_range(const float* centres, int cstride, int j0, int j1, int nsample,
                                int32_t* idx, int tid) const {
  const int per = 4 * max_nsample_ + 64;
  int32_t* scratch = thread_scratch_.data() + size_t(tid) * per;
  for (int j = j0; j < j1; ++j) {
    const float* c = centres + int64_t(j) * cstride;
    query_one(c[0], c[1], c[2], nsample, idx + int64_t(j) * nsample, scratch);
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
