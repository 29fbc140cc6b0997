// Furthest point sampling, same result as furthest_point_sample (fps.h, docs/model.md
// §8.5), with the work cut by a grid: the running minimum T of a point can only drop when the
// new sample is closer than T, and every T is <= D, the value of the sample just taken (the
// argmax). So a cell whose bounding box lies farther than sqrt(D) (with a float-safe margin)
// is left alone, and after the first samples most cells are. Each cell keeps its own maximum
// (lowest index among ties; points of a cell are in index order), the global argmax is taken
// over the cells: exactly the argmax, ties -> lowest index, of the full scan.
#pragma once
#include <atomic>
#include <cstdint>
#include <vector>

namespace mmism {

class FpsGrid {
 public:
  void reserve(int max_points);
  // xyz: n points (stride floats apart); writes npoint indices. Publishes progress like
  // furthest_point_sample_publish when `progress` is given.
  void run(const float* xyz, int stride, int n, int npoint, int32_t* out,
           std::atomic<int>* progress = nullptr, int every = 1);

 private:
  void build(const float* xyz, int stride, int n);
  int ncell_ = 0;                          // non-empty cells, padded to 16 in the cell arrays
  std::vector<float> x_, y_, z_, t_;       // active points in cell order (+16 padding)
  std::vector<int32_t> id_, cell_of_;
  std::vector<int32_t> start_;             // per cell (+1)
  std::vector<float> lox_, loy_, loz_, hix_, hiy_, hiz_;  // per cell: bounds of its points
  std::vector<float> cmax_;                // per cell: max T
  std::vector<float> cidx_;                // per cell: lowest point index with that max (a float,
                                           // exact below 2^24, for the packet argmax)
  std::vector<int32_t> grid_;              // dense cell id -> compact cell, scratch
};

}  // namespace mmism
