// The panel's colour maps (src/io/vis_colour.h) against their oracle, the OpenCV calls they
// replace: a per-pixel level image through cv::applyColorMap (or a per-pixel palette image),
// enlarged with cv::resize(INTER_NEAREST). Exactly equal, into a tile that is a view.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "src/io/vis_colour.h"

using namespace mmism::io;

namespace {

constexpr int kW = 37, kH = 23;  // odd sizes: no row or column left out

cv::Mat enlarged(const cv::Mat& small) {
  cv::Mat big;
  cv::resize(small, big, {2 * small.cols, 2 * small.rows}, 0, 0, cv::INTER_NEAREST);
  return big;
}

// A panel-sized canvas with the tile in its middle, so the tile is a non-contiguous view.
struct Canvas {
  cv::Mat all = cv::Mat(2 * kH + 10, 2 * kW + 30, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::Mat tile = all(cv::Rect(11, 4, 2 * kW, 2 * kH));
};

}  // namespace

TEST(PanelColours, DepthIsTurboOfTheLevelEnlarged) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.5f, 6.f);
  std::vector<float> depth(kW * kH);
  for (float& d : depth) d = u(rng);
  depth[0] = std::numeric_limits<float>::quiet_NaN();
  depth[1] = std::numeric_limits<float>::infinity();
  depth[2] = 0.f;
  depth[3] = 0.5f;  // the level's bounds and beyond
  depth[4] = 4.5f;
  const float lo = 0.5f, hi = 4.5f;
  // Oracle: the level as rounded by std::lround, turbo by cv::applyColorMap, invalid black.
  cv::Mat grey(kH, kW, CV_8UC1), colour;
  for (int i = 0; i < kW * kH; ++i) {
    const float d = depth[i];
    grey.data[i] = std::isfinite(d) && d > 0 ? uint8_t(std::lround(255.f * (1.f - std::clamp((d - lo) / (hi - lo), 0.f, 1.f)))) : 0;
  }
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  for (int i = 0; i < kW * kH; ++i)
    if (!(std::isfinite(depth[i]) && depth[i] > 0)) colour.at<cv::Vec3b>(i / kW, i % kW) = cv::Vec3b(0, 0, 0);
  Canvas c;
  const cv::Mat outside = c.all.clone();
  depth_colours_2x(depth.data(), kW, kH, lo, hi, c.tile);
  EXPECT_EQ(cv::norm(c.tile, enlarged(colour), cv::NORM_INF), 0);
  c.tile.setTo(cv::Scalar(1, 2, 3));
  EXPECT_EQ(cv::norm(c.all, outside, cv::NORM_INF), 0) << "wrote outside the tile";
}

TEST(PanelColours, LevelRoundsLikeLround) {
  // Every float in the level's range whose scaled value lies near a half: lround's ties.
  for (float d = 0.5f; d < 4.5f; d = std::nextafter(d, 5.f) + 1e-5f) {
    const float v = 255.f * (1.f - std::clamp((d - 0.5f) / 4.f, 0.f, 1.f));
    ASSERT_EQ(depth_level(d, 0.5f, 4.5f), std::lround(v)) << d;
  }
}

TEST(PanelColours, LabelsArePaletteEnlarged) {
  std::mt19937 rng(5);
  std::vector<uint8_t> labels(kW * kH);
  for (auto& l : labels) l = uint8_t(rng() & 255);
  cv::Mat colour(kH, kW, CV_8UC3);
  for (int i = 0; i < kW * kH; ++i) colour.at<cv::Vec3b>(i / kW, i % kW) = class_palette()[labels[i]];
  Canvas c;
  const cv::Mat outside = c.all.clone();
  class_colours_2x(labels.data(), kW, kH, c.tile);
  EXPECT_EQ(cv::norm(c.tile, enlarged(colour), cv::NORM_INF), 0);
  c.tile.setTo(cv::Scalar(1, 2, 3));
  EXPECT_EQ(cv::norm(c.all, outside, cv::NORM_INF), 0) << "wrote outside the tile";
}
