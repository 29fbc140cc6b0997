// Trivial depth completion baselines for `mmism eval --baseline`: the model's sparse input
// (docs/model.md §1: the 64x48 grid sparse[r][c] = D[4r+2][4c+2] of the 256x192 LiDAR map D;
// 0, NaN, negative and > max_depth missing) upsampled back to every pixel. Grid cell (r, c)
// sits at pixel (4c+2, 4r+2) (scaled for other map sizes).
//   nearest:  the nearest grid cell's depth; a missing cell takes the nearest valid cell within
//             2 cells (ties: row-major first), else 0.
//   bilinear: bilinear weights of the 4 surrounding cells (clamped at the border), renormalised
//             over the valid ones; no valid one -> the nearest rule.
#pragma once
#include <string>
#include <vector>

namespace mmism::eval {

enum class DepthBaseline { kNone, kLidarNearest, kLidarBilinear };

// "lidar-bilinear" / "lidar-nearest"; throws std::invalid_argument naming the accepted values.
DepthBaseline parse_depth_baseline(const std::string& name);
const char* depth_baseline_name(DepthBaseline b);

constexpr int kSparseW = 64, kSparseH = 48;

// The sparse grid (metres, 0 = missing) of a width x height LiDAR map in metres.
std::vector<float> sparse_grid(const float* lidar_m, int width, int height, float max_depth = 10.f);

// The grid upsampled to width x height with `b` (not kNone).
std::vector<float> upsample_sparse(const std::vector<float>& grid, int width, int height, DepthBaseline b);

}  // namespace mmism::eval
