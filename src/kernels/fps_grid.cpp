#include "src/kernels/fps_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "src/kernels/point_common.h"

namespace mmism {
namespace {

using pointops::fps_skipped;
using pointops::sq_dist;

constexpr int kCellsPerAxis = 20;  // <= 8000 dense cells; ~30-60 points per non-empty cell
constexpr float kInf = std::numeric_limits<float>::infinity();

}  // namespace

void FpsGrid::reserve(int max_points) {
  const size_t n = size_t(std::max(max_points, 1)) + 16;
  for (auto* v : {&x_, &y_, &z_, &t_}) v->assign(n, 0.f);
  id_.assign(n, 0);
  cell_of_.assign(n, 0);
  const size_t dense = size_t(kCellsPerAxis + 1) * (kCellsPerAxis + 1) * (kCellsPerAxis + 1);
  grid_.assign(dense + 1, 0);
  const size_t c = std::min(dense, n) + 16;
  start_.assign(c + 1, 0);
  for (auto* v : {&lox_, &loy_, &loz_, &hix_, &hiy_, &hiz_, &cmax_}) v->assign(c, 0.f);
  cidx_.assign(c, 0);
}

void FpsGrid::build(const float* xyz, int stride, int n) {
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
  const double inv_h = ext > 0 ? kCellsPerAxis / ext : 0.0;
  int dims[3];
  for (int k = 0; k < 3; ++k) dims[k] = std::min(kCellsPerAxis, int((hi[k] - lo[k]) * inv_h)) + 1;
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
    cidx_[c] = id_[start_[c]];
  }
  // Padding cells: never visited (infinitely far), never the argmax.
  for (int c = ncell_; c < pointops::round_up(ncell_, pointops::kLanes); ++c) {
    lox_[c] = loy_[c] = loz_[c] = kInf, hix_[c] = hiy_[c] = hiz_[c] = kInf;
    cmax_[c] = -kInf, cidx_[c] = std::numeric_limits<int32_t>::max();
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
  [[maybe_unused]] const int cells16 = pointops::round_up(ncell_, pointops::kLanes);
  // The first sample is index 0 even when it is itself skipped (distances from it still count).
  float px = xyz[0], py = xyz[1], pz = xyz[2];
  float D = kInf;  // every T <= D: the value of the sample just taken
  for (int j = 1; j < npoint; ++j) {
    if (progress && j % every == 0) progress->store(j, std::memory_order_release);
    // Cells to visit: squared distance from p to the cell box, in float with a 1e-5 margin
    // that covers the rounding of both this bound and the points' d2 (see header).
    const float lim = D * (1.0f + 1e-5f);
#ifdef __AVX512F__
    const __m512 vx = _mm512_set1_ps(px), vy = _mm512_set1_ps(py), vz = _mm512_set1_ps(pz);
    const __m512 z0 = _mm512_setzero_ps(), vlim = _mm512_set1_ps(lim);
    for (int c0 = 0; c0 < cells16; c0 += 16) {
      const __m512 ex = _mm512_max_ps(_mm512_max_ps(_mm512_sub_ps(_mm512_loadu_ps(&lox_[c0]), vx),
                                                    _mm512_sub_ps(vx, _mm512_loadu_ps(&hix_[c0]))), z0);
      const __m512 ey = _mm512_max_ps(_mm512_max_ps(_mm512_sub_ps(_mm512_loadu_ps(&loy_[c0]), vy),
                                                    _mm512_sub_ps(vy, _mm512_loadu_ps(&hiy_[c0]))), z0);
      const __m512 ez = _mm512_max_ps(_mm512_max_ps(_mm512_sub_ps(_mm512_loadu_ps(&loz_[c0]), vz),
                                                    _mm512_sub_ps(vz, _mm512_loadu_ps(&hiz_[c0]))), z0);
      const __m512 b = pointops::sq_norm16(ex, ey, ez);
      unsigned visit = _mm512_cmp_ps_mask(b, vlim, _CMP_LE_OQ);
      if (c0 + 16 > ncell_) visit &= (1u << (ncell_ - c0)) - 1u;  // never the padding cells
      while (visit) {
        const int c = c0 + __builtin_ctz(visit);
        visit &= visit - 1;
        const int s = start_[c], e = start_[c + 1];
        __m512 best = _mm512_set1_ps(-kInf);
        __m512i bpos = _mm512_setzero_si512();
        __m512i pos = pointops::lane_indices(s);
        for (int k = s; k < e; k += 16) {
          const __mmask16 live = __mmask16(e - k >= 16 ? 0xFFFFu : (1u << (e - k)) - 1u);
          const __m512 d = pointops::sq_norm16(_mm512_sub_ps(_mm512_loadu_ps(&x_[k]), vx),
                                               _mm512_sub_ps(_mm512_loadu_ps(&y_[k]), vy),
                                               _mm512_sub_ps(_mm512_loadu_ps(&z_[k]), vz));
          const __m512 t = _mm512_min_ps(d, _mm512_loadu_ps(&t_[k]));
          _mm512_mask_storeu_ps(&t_[k], live, t);
          const __mmask16 gt = _mm512_mask_cmp_ps_mask(live, t, best, _CMP_GT_OQ);
          best = _mm512_mask_mov_ps(best, gt, t);
          bpos = _mm512_mask_mov_epi32(bpos, gt, pos);
          pos = _mm512_add_epi32(pos, _mm512_set1_epi32(16));
        }
        int bp;
        pointops::first_max16(best, bpos, &cmax_[c], &bp);
        cidx_[c] = id_[bp];
      }
    }
    // Global argmax over the cells: max value, lowest point index among ties.
    __m512 bv = _mm512_set1_ps(-kInf);
    __m512i bi = _mm512_set1_epi32(std::numeric_limits<int32_t>::max());
    for (int c0 = 0; c0 < cells16; c0 += 16) {
      const __m512 v = _mm512_loadu_ps(&cmax_[c0]);
      const __m512i i = _mm512_loadu_si512(&cidx_[c0]);
      const __mmask16 gt = _mm512_cmp_ps_mask(v, bv, _CMP_GT_OQ);
      const __mmask16 eq = _mm512_mask_cmplt_epi32_mask(_mm512_cmp_ps_mask(v, bv, _CMP_EQ_OQ), i, bi);
      bv = _mm512_mask_mov_ps(bv, gt | eq, v);
      bi = _mm512_mask_mov_epi32(bi, gt | eq, i);
    }
    float m;
    int old;
    pointops::first_max16(bv, bi, &m, &old);
#else
    for (int c = 0; c < ncell_; ++c) {
      const float ex = std::max(std::max(lox_[c] - px, px - hix_[c]), 0.f);
      const float ey = std::max(std::max(loy_[c] - py, py - hiy_[c]), 0.f);
      const float ez = std::max(std::max(loz_[c] - pz, pz - hiz_[c]), 0.f);
      if (!(pointops::sq_norm(ex, ey, ez) <= lim)) continue;
      float best = -kInf;
      int bp = start_[c];
      for (int k = start_[c]; k < start_[c + 1]; ++k) {
        t_[k] = std::min(sq_dist(x_[k], y_[k], z_[k], px, py, pz), t_[k]);
        if (t_[k] > best) best = t_[k], bp = k;
      }
      cmax_[c] = best;
      cidx_[c] = id_[bp];
    }
    float m = -kInf;
    int old = 0;
    for (int c = 0; c < ncell_; ++c)
      if (cmax_[c] > m || (cmax_[c] == m && cidx_[c] < old)) m = cmax_[c], old = cidx_[c];
#endif
    out[j] = old;
    D = m;
    const float* q = xyz + int64_t(old) * stride;
    px = q[0], py = q[1], pz = q[2];
  }
  if (progress) progress->store(npoint, std::memory_order_release);
}

}  // namespace mmism
