// Ball query with the exact semantics of docs/model.md §8.5 / point_ops.py: for each centre,
// scan the points in index order, accept d2 < r2 (d2 = ((dx*dx + dy*dy) + dz*dz) in float32,
// r2 = float(r)*float(r)), stop after nsample hits; the first hit fills every slot, later hits
// overwrite slots 1, 2, ...; no hit -> all slots 0.
//
// The fast version bins the points into a uniform grid of cells of side r (points of a cell
// contiguous, cells x-fastest, so a run of cells along x is one contiguous range). A centre
// visits, for each (y, z) row of cells within reach, only the x-run its ball can touch (its
// extent from the row's y-z distance, with a float-safe margin), tests every point of the run,
// and sets the hits' bits in a bitmap over the point indices; reading the bitmap upwards gives
// the first nsample hits in index order, so the result equals the full scan exactly.
#pragma once
#include <cstdint>
#include <vector>

namespace mmism {

class BallQueryGrid {
 public:
  // Plans buffers for up to max_points points, nsample <= max_nsample, `max_threads` threads.
  void reserve(int max_points, int max_nsample, int max_threads);
  // Bins n points (xyz + i*stride) for queries of radius r. Non-finite points never match and
  // are left out.
  void build(const float* xyz, int stride, int n, float radius);
  // idx: m x nsample. Centres at centres + j*cstride.
  void query(const float* centres, int cstride, int m, int nsample, int32_t* idx, int threads);

  // Centres [j0, j1) only (rows j of idx), with thread slot `tid` (< max_threads) of scratch;
  // safe to call concurrently with distinct tids after build().
  void query_range(const float* centres, int cstride, int j0, int j1, int nsample, int32_t* idx,
                   int tid) const;

  int num_cells() const { return ncell_; }
  int max_threads() const { return max_threads_; }

 private:
  float r2_ = 0;
  double reach_ = 0;                    // r with the float-safe margin
  int n_ = 0, nx_ = 0, ny_ = 0, nz_ = 0, ncell_ = 0, max_threads_ = 0, max_points_ = 0;
  double lo_[3] = {0, 0, 0}, h_ = 0, inv_h_ = 0;
  std::vector<int32_t> start_;          // ncell + 1
  std::vector<int32_t> cell_of_;        // per point, -1 if left out
  std::vector<int32_t> order_;          // point indices in cell order (+16 padding)
  std::vector<float> sx_, sy_, sz_;     // coordinates in cell order (+16 padding)
  mutable std::vector<uint64_t> bits_;  // per thread: a bitmap over the point indices, all 0
                                        // between queries
  int words() const { return (max_points_ + 63) / 64 + 1; }
  void query_one(float cx, float cy, float cz, int nsample, int32_t* row, uint64_t* bits) const;
};

// Plain full scan: the test oracle.
void ball_query_naive(const float* xyz, int stride, int n, const float* centres, int cstride, int m,
                      float radius, int nsample, int32_t* idx);

}  // namespace mmism
