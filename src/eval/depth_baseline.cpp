#include "src/eval/depth_baseline.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mmism::eval {

DepthBaseline parse_depth_baseline(const std::string& name) {
  if (name == "lidar-bilinear") return DepthBaseline::kLidarBilinear;
  if (name == "lidar-nearest") return DepthBaseline::kLidarNearest;
  throw std::invalid_argument("unknown depth baseline '" + name + "' (use lidar-bilinear or lidar-nearest)");
}

const char* depth_baseline_name(DepthBaseline b) {
  switch (b) {
    case DepthBaseline::kLidarBilinear: return "lidar-bilinear";
    case DepthBaseline::kLidarNearest: return "lidar-nearest";
    case DepthBaseline::kNone: break;
  }
  return "none";
}

std::vector<float> sparse_grid(const float* lidar_m, int width, int height, float max_depth) {
  std::vector<float> g(static_cast<size_t>(kSparseW) * kSparseH, 0.f);
  for (int r = 0; r < kSparseH; ++r)
    for (int c = 0; c < kSparseW; ++c) {
      const int v = std::min(height - 1, (4 * r + 2) * height / 192);
      const int u = std::min(width - 1, (4 * c + 2) * width / 256);
      const float d = lidar_m[static_cast<size_t>(v) * width + u];
      g[static_cast<size_t>(r) * kSparseW + c] = (d > 0 && d <= max_depth) ? d : 0.f;  // NaN fails both
    }
  return g;
}

namespace {

float cell(const std::vector<float>& g, int r, int c) { return g[static_cast<size_t>(r) * kSparseW + c]; }

float nearest_valid(const std::vector<float>& g, double gr, double gc) {
  const int r0 = std::clamp(static_cast<int>(std::lround(gr)), 0, kSparseH - 1);
  const int c0 = std::clamp(static_cast<int>(std::lround(gc)), 0, kSparseW - 1);
  if (cell(g, r0, c0) > 0) return cell(g, r0, c0);
  float best = 0;
  double best_d2 = 1e30;
  for (int r = std::max(0, r0 - 2); r <= std::min(kSparseH - 1, r0 + 2); ++r)
    for (int c = std::max(0, c0 - 2); c <= std::min(kSparseW - 1, c0 + 2); ++c) {
      const double d2 = (r - gr) * (r - gr) + (c - gc) * (c - gc);
      if (cell(g, r, c) > 0 && d2 < best_d2) {
        best_d2 = d2;
        best = cell(g, r, c);
      }
    }
  return best;
}

}  // namespace

std::vector<float> upsample_sparse(const std::vector<float>& grid, int width, int height, DepthBaseline b) {
  std::vector<float> out(static_cast<size_t>(width) * height, 0.f);
  for (int v = 0; v < height; ++v) {
    // Pixel (u, v) in 256x192 units, then grid coordinates: cell c at pixel 4c + 2.
    const double gr = std::clamp(((v + 0.5) * 192.0 / height - 0.5 - 2.0) / 4.0, 0.0, kSparseH - 1.0);
    for (int u = 0; u < width; ++u) {
      const double gc = std::clamp(((u + 0.5) * 256.0 / width - 0.5 - 2.0) / 4.0, 0.0, kSparseW - 1.0);
      float d = 0;
      if (b == DepthBaseline::kLidarBilinear) {
        const int r0 = std::min(static_cast<int>(gr), kSparseH - 2), c0 = std::min(static_cast<int>(gc), kSparseW - 2);
        const double fr = gr - r0, fc = gc - c0;
        double sw = 0, sd = 0;
        for (int dr = 0; dr < 2; ++dr)
          for (int dc = 0; dc < 2; ++dc) {
            const float z = cell(grid, r0 + dr, c0 + dc);
            const double w = (dr ? fr : 1 - fr) * (dc ? fc : 1 - fc);
            if (z > 0 && w > 0) {
              sw += w;
              sd += w * z;
            }
          }
        d = sw > 0 ? static_cast<float>(sd / sw) : nearest_valid(grid, gr, gc);
      } else {
        d = nearest_valid(grid, gr, gc);
      }
      out[static_cast<size_t>(v) * width + u] = d;
    }
  }
  return out;
}

}  // namespace mmism::eval
