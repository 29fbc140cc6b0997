#include "src/kernels/fps_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::fps_skipped;

constexpr int kMaxCellsPerAxis = 20;  // <= 9261 dense cells (the planned grid)

// Cells per axis for `active` points: about 10 points per dense cell. Finer grids cost more per
// sample (every cell's box test and the argmax over cells), coarser ones more point updates;
// measured on the SA inputs (docs/performance.md): 20000 points best at 12-13, 2048 at 6, 512 at 4.
int cells_per_axis(int active) {
  return std::min(kMaxCellsPerAxis, std::max(4, int(std::lround(std::cbrt(active / 10.0)))));
}
constexpr float kInf = std::numeric_limits<float>::infinity();

}  // namespace

void FpsGrid::reserve(int max_points) {
  const size_t n = size_t(std::max(max_points, 1)) + 16;
  for (auto* v : {&x_, &y_, &z_, &t_}) v->assign(n, 0.f);
  id_.assign(n, 0);
  cell_of_.assign(n, 0);
  const size_t dense = size_t(kMaxCellsPerAxis + 1) * (kMaxCellsPerAxis + 1) * (kMaxCellsPerAxis + 1);
  grid_.assign(dense + 1, 0);
  const size_t c = std::min(dense, n) + 16;
  start_.assign(c + 1, 0);
  for (auto* v : {&lox_, &loy_, &loz_, &hix_, &hiy_, &hiz_, &cmax_}) v->assign(c, 0.f);
  cidx_.assign(c, 0);
}

void FpsGrid::build(const float* xyz, int stride, int n) {
  if (n > pointops::kMaxPacketIndex)  // lane indices are floats (point_common.h)
    throw std::length_error("FpsGrid: " + std::to_string(n) + " points, at most 2^24");
  if (size_t(n) + 16 > x_.size()) reserve(n);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  int active = 0;
  for (int i = 0; i < n; ++i) {
    const float* p = xyz + int64_t(i) * stride;
    if (fps_skipped(p[0], p[1], p[2])) {
      cell_of_[i] = -1;
      continue;
    }
    cell_of_[i] = 0;
    ++active;
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], double(p[k])), hi[k] = std::max(hi[k], double(p[k]));
  }
  ncell_ = 0;
  if (active == 0) return;
  const double ext = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  const int per_axis = cells_per_axis(active);
  const double inv_h = ext > 0 ? per_axis / ext : 0.0;
  int dims[3];
  for (int k = 0; k < 3; ++k) dims[k] = std::min(per_axis, int((hi[k] - lo[k]) * inv_h)) + 1;
  const int dense = dims[0] * dims[1] * dims[2];
  std::fill(grid_.begin(), grid_.begin() + dense + 1, 0);
  for (int i = 0; i < n; ++i) {
    if (cell_of_[i] < 0) continue;
    const float* p = xyz + int64_t(i) * stride;
    int c[3];
    for (int k = 0; k < 3; ++k) c[k] = std::min(dims[k] - 1, std::max(0, int((double(p[k]) - lo[k]) * inv_h)));
    cell_of_[i] = (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    ++grid_[cell_of_[i] + 1];
  }
  // Compact the non-empty cells; start_ as running cursors, then shifted back.
  int pos = 0;
  for (int d = 0; d < dense; ++d) {
    const int cnt = grid_[d + 1];
    if (cnt == 0) {
      grid_[d + 1] = -1;
      continue;
    }
    start_[ncell_] = pos;
    grid_[d + 1] = ncell_++;
    pos += cnt;
  }
  start_[ncell_] = pos;
  for (int i = 0; i < n; ++i) {
    if (cell_of_[i] < 0) continue;
    const int c = grid_[cell_of_[i] + 1];
    const int at = start_[c]++;
    const float* p = xyz + int64_t(i) * stride;
    x_[at] = p[0], y_[at] = p[1], z_[at] = p[2], t_[at] = 1e10f, id_[at] = i;
  }
  for (int c = ncell_; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
  for (int k = pos; k < pos + 16; ++k) x_[k] = y_[k] = z_[k] = 0.f, t_[k] = -1.f, id_[k] = 0;
  for (int c = 0; c < ncell_; ++c) {
    float l[3] = {kInf, kInf, kInf}, h[3] = {-kInf, -kInf, -kInf};
    for (int k = start_[c]; k < start_[c + 1]; ++k) {
      l[0] = std::min(l[0], x_[k]), h[0] = std::max(h[0], x_[k]);
      l[1] = std::min(l[1], y_[k]), h[1] = std::max(h[1], y_[k]);
      l[2] = std::min(l[2], z_[k]), h[2] = std::max(h[2], z_[k]);
    }
    lox_[c] = l[0], loy_[c] = l[1], loz_[c] = l[2], hix_[c] = h[0], hiy_[c] = h[1], hiz_[c] = h[2];
    cmax_[c] = 1e10f;
    cidx_[c] = float(id_[start_[c]]);
  }
  // Padding cells: never visited (infinitely far), never the argmax.
  for (int c = ncell_; c < pointops::round_up(ncell_, pointops::kLanes); ++c) {
    lox_[c] = loy_[c] = loz_[c] = kInf, hix_[c] = hiy_[c] = hiz_[c] = kInf;
    cmax_[c] = -kInf, cidx_[c] = float(pointops::kMaxPacketIndex);
  }
}

void FpsGrid::run(const float* xyz, int stride, int n, int npoint, int32_t* out,
                  std::atomic<int>* progress, int every) {
  if (npoint <= 0) return;
  build(xyz, stride, n);
  out[0] = 0;
  if (ncell_ == 0) {  // every point skipped: every argmax is index 0 (all values -1)
    std::fill(out, out + npoint, 0);
    if (progress) progress->store(npoint, std::memory_order_release);
    return;
  }
  using namespace Eigen::internal;
  using pointops::Packet;
  constexpr int kP = pointops::kPacket;
  const Packet step = pset1<Packet>(float(kP));
  const int cells16 = pointops::round_up(ncell_, pointops::kLanes);
  // The first sample is index 0 even when it is itself skipped (distances from it still count).
  float px = xyz[0], py = xyz[1], pz = xyz[2];
  float D = kInf;  // every T <= D: the value of the sample just taken
  for (int j = 1; j < npoint; ++j) {
    if (progress && j % every == 0) progress->store(j, std::memory_order_release);
    // Cells to visit: squared distance from p to the cell box, in float with a 1e-5 margin
    // that covers the rounding of both this bound and the points' d2 (see header).
    const float lim = D * (1.0f + 1e-5f);
    const Packet vx = pset1<Packet>(px), vy = pset1<Packet>(py), vz = pset1<Packet>(pz);
    const Packet z0 = pset1<Packet>(0.f), vlim = pset1<Packet>(lim);
    alignas(64) float box[kP];
    for (int c0 = 0; c0 < cells16; c0 += kP) {
      // max(max(lo - p, p - hi), 0) per axis (pmax(a, b) is b where a or b is NaN).
      const Packet ex = pmax(z0, pmax(psub(vx, ploadu<Packet>(&hix_[c0])), psub(ploadu<Packet>(&lox_[c0]), vx)));
      const Packet ey = pmax(z0, pmax(psub(vy, ploadu<Packet>(&hiy_[c0])), psub(ploadu<Packet>(&loy_[c0]), vy)));
      const Packet ez = pmax(z0, pmax(psub(vz, ploadu<Packet>(&hiz_[c0])), psub(ploadu<Packet>(&loz_[c0]), vz)));
      const Packet b = pointops::sq_norm_p(ex, ey, ez);
      if (!predux_any(pcmp_le(b, vlim))) continue;
      pstore(box, b);
      for (int l = 0, nl = std::min(kP, ncell_ - c0); l < nl; ++l) {  // never the padding cells
        if (!(box[l] <= lim)) continue;
        const int c = c0 + l;
        const int s = start_[c], e = start_[c + 1];
        Packet best = pset1<Packet>(-kInf);
        Packet bpos = pset1<Packet>(0.f);
        Packet pos = pointops::lane_indices(s);
        for (int k = s; k < e; k += kP) {
          const Packet d = pointops::sq_norm_p(psub(ploadu<Packet>(&x_[k]), vx), psub(ploadu<Packet>(&y_[k]), vy),
                                               psub(ploadu<Packet>(&z_[k]), vz));
          const Packet old = ploadu<Packet>(&t_[k]);
          Packet t = pmin(old, d);
          if (e - k < kP) {  // the cell's last packet: the lanes past e belong to the next cell
            const Packet live = pcmp_lt(pos, pset1<Packet>(float(e)));
            t = pselect(live, t, old);
            pstoreu(&t_[k], t);
            pointops::max_step(pselect(live, t, pset1<Packet>(-kInf)), pos, best, bpos);
          } else {
            pstoreu(&t_[k], t);
            pointops::max_step(t, pos, best, bpos);
          }
          pos = padd(pos, step);
        }
        int bp;
        pointops::first_max(best, bpos, &cmax_[c], &bp);
        cidx_[c] = float(id_[bp]);
      }
    }
    // Global argmax over the cells: max value, lowest point index among ties.
    Packet bv = pset1<Packet>(-kInf);
    Packet bi = pset1<Packet>(float(pointops::kMaxPacketIndex));
    for (int c0 = 0; c0 < cells16; c0 += kP) {
      const Packet v = ploadu<Packet>(&cmax_[c0]);
      const Packet i = ploadu<Packet>(&cidx_[c0]);
      const Packet take = por(pcmp_lt(bv, v), pand(pcmp_eq(v, bv), pcmp_lt(i, bi)));
      bv = pselect(take, v, bv);
      bi = pselect(take, i, bi);
    }
    float m;
    int old;
    pointops::first_max(bv, bi, &m, &old);
    out[j] = old;
    D = m;
    const float* q = xyz + int64_t(old) * stride;
    px = q[0], py = q[1], pz = q[2];
  }
  if (progress) progress->store(npoint, std::memory_order_release);
}

}  // namespace mmism
