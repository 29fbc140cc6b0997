// Counting input points inside decoded boxes (docs/model.md §8.9 "drop boxes with < 5
// sampled points inside"): the inclusive float64 test of det3d.py along the box's rotated axes.
// A coarse uniform grid over the points limits each box to the cells its corner bounds touch,
// and counting stops at the cap (only count >= min_points matters).
#pragma once
#include <cstdint>
#include <vector>

#include "src/geometry/oriented_box.h"

namespace mmism {

class BoxPointCounter {
 public:
  void reserve(int max_points);
  // xyz: n points at xyz + i*stride (float32, finite).
  void build(const float* xyz, int stride, int n);
  // min(number of points inside b, cap).
  int count(const OrientedBox& b, int cap) const;

 private:
  int n_ = 0, nx_ = 0, ny_ = 0, nz_ = 0;
  double lo_[3] = {0, 0, 0}, h_ = 1, inv_h_ = 1;
  std::vector<int32_t> start_, cell_of_;
  std::vector<double> sx_, sy_, sz_;  // coordinates in cell order
};

// Plain full count: the test oracle.
int count_points_in_box_naive(const float* xyz, int stride, int n, const OrientedBox& b);

}  // namespace mmism
