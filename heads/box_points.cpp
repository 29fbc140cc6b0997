#include "heads/box_points.h"

#include <algorithm>
#include <cmath>

namespace mmism {
namespace {

constexpr double kCell = 0.25;        // metres
constexpr int64_t kMaxCells = 1 << 16;

}  // namespace

void BoxPointCounter::reserve(int max_points) {
  start_.assign(kMaxCells + 1, 0);
  cell_of_.assign(max_points, 0);
  sx_.assign(max_points, 0);
  sy_.assign(max_points, 0);
  sz_.assign(max_points, 0);
}

void BoxPointCounter::build(const float* xyz, int stride, int n) {
  if (n > int(cell_of_.size())) reserve(n);
  n_ = n;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(xyz[int64_t(i) * stride + k]));
      hi[k] = std::max(hi[k], double(xyz[int64_t(i) * stride + k]));
    }
  if (n == 0) {
    nx_ = ny_ = nz_ = 0;
    return;
  }
  double h = kCell;
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  if (extent / h > 1e6) h = extent / 1e6;
  int64_t d[3];
  for (;;) {
    for (int k = 0; k < 3; ++k) d[k] = int64_t(std::floor((hi[k] - lo[k]) / h)) + 1;
    if (d[0] * d[1] * d[2] <= kMaxCells) break;
    h *= 1.25;
  }
  nx_ = int(d[0]), ny_ = int(d[1]), nz_ = int(d[2]);
  h_ = h;
  inv_h_ = 1.0 / h;
  for (int k = 0; k < 3; ++k) lo_[k] = lo[k];
  const int ncell = nx_ * ny_ * nz_;
  std::fill(start_.begin(), start_.begin() + ncell + 1, 0);
  for (int i = 0; i < n; ++i) {
    int c[3];
    for (int k = 0; k < 3; ++k) {
      c[k] = int(std::floor((double(xyz[int64_t(i) * stride + k]) - lo_[k]) * inv_h_));
      c[k] = std::min(std::max(c[k], 0), int(d[k]) - 1);
    }
    cell_of_[i] = (c[2] * ny_ + c[1]) * nx_ + c[0];
    ++start_[cell_of_[i] + 1];
  }
  for (int c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
  for (int i = 0; i < n; ++i) {
    const int pos = start_[cell_of_[i]]++;
    sx_[pos] = xyz[int64_t(i) * stride + 0];
    sy_[pos] = xyz[int64_t(i) * stride + 1];
    sz_[pos] = xyz[int64_t(i) * stride + 2];
  }
  for (int c = ncell; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
}

int BoxPointCounter::count(const OrientedBox& b, int cap) const {
  if (n_ == 0 || cap <= 0) return 0;
  double lo[3], hi[3];
  box_corner_bounds(b, lo, hi);
  for (int k = 0; k < 3; ++k)
    if (!(std::isfinite(lo[k]) && std::isfinite(hi[k]))) return 0;  // NaN boxes hold nothing
  const BoxInsideTest test(b);
  const int dims[3] = {nx_, ny_, nz_};
  int c0[3], c1[3];
  for (int k = 0; k < 3; ++k) {
    // A margin of a millimetre: points on the faces pass the inclusive test.
    const double a = std::floor((lo[k] - 1e-3 - lo_[k]) * inv_h_), z = std::floor((hi[k] + 1e-3 - lo_[k]) * inv_h_);
    c0[k] = int(std::max(a, 0.0));
    c1[k] = int(std::min(z, double(dims[k] - 1)));
    if (c0[k] > c1[k]) return 0;
  }
  int cnt = 0;
  for (int iz = c0[2]; iz <= c1[2]; ++iz)
    for (int iy = c0[1]; iy <= c1[1]; ++iy) {
      // Cells along x of one row are contiguous in cell order: one run.
      const int base = (iz * ny_ + iy) * nx_;
      const int s = start_[base + c0[0]], e = start_[base + c1[0] + 1];
      for (int p = s; p < e; ++p)
        if (test.inside(sx_[p], sy_[p], sz_[p]) && ++cnt >= cap) return cnt;
    }
  return cnt;
}

int count_points_in_box_naive(const float* xyz, int stride, int n, const OrientedBox& b) {
  const BoxInsideTest test(b);
  int cnt = 0;
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    cnt += test.inside(p[0], p[1], p[2]);
  }
  return cnt;
}

}  // namespace mmism
