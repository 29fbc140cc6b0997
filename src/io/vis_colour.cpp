// Colour maps of vis_colour.h.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "src/io/vis_colour.h"

namespace mmism::io {

namespace {

// Writes colour_of(x) for the input pixels of one row into two tile rows, 2 x 2 per pixel.
template <class ColourOf>
void put_row_2x(cv::Mat& tile, int y, int width, const ColourOf& colour_of) {
  cv::Vec3b* top = tile.ptr<cv::Vec3b>(2 * y);
  cv::Vec3b* bottom = tile.ptr<cv::Vec3b>(2 * y + 1);
  for (int x = 0; x < width; ++x) {
    const cv::Vec3b c = colour_of(x);
    top[2 * x] = top[2 * x + 1] = bottom[2 * x] = bottom[2 * x + 1] = c;
  }
}

}  // namespace

const Palette& class_palette() {
  static const Palette p = [] {
    Palette out{};
    cv::Mat hsv(1, 256, CV_8UC3), bgr;
    for (int k = 0; k < 256; ++k)
      hsv.at<cv::Vec3b>(0, k) = cv::Vec3b(uchar(std::fmod(k * 0.618033988749895, 1.0) * 180.0), 200, 255);
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    for (int k = 0; k < 256; ++k) out[k] = bgr.at<cv::Vec3b>(0, k);
    return out;
  }();
  return p;
}

const Palette& turbo_palette() {
  static const Palette p = [] {
    Palette out{};
    cv::Mat ramp(1, 256, CV_8UC1), colours;
    for (int k = 0; k < 256; ++k) ramp.at<uchar>(0, k) = uchar(k);
    cv::applyColorMap(ramp, colours, cv::COLORMAP_TURBO);
    for (int k = 0; k < 256; ++k) out[k] = colours.at<cv::Vec3b>(0, k);
    return out;
  }();
  return p;
}

uint8_t depth_level(float d, float lo, float hi) {
  const float v = 255.f * (1.f - std::clamp((d - lo) / (hi - lo), 0.f, 1.f));
  return static_cast<uint8_t>(double(v) + 0.5);  // = std::lround(v): exact in double for v >= 0
}

void depth_colours_2x(const float* depth, int width, int height, float lo, float hi, cv::Mat tile) {
  const Palette& turbo = turbo_palette();
  for (int y = 0; y < height; ++y) {
    const float* row = depth + int64_t(y) * width;
    put_row_2x(tile, y, width, [&](int x) {
      const float d = row[x];
      return std::isfinite(d) && d > 0 ? turbo[depth_level(d, lo, hi)] : cv::Vec3b(0, 0, 0);
    });
  }
}

void class_colours_2x(const uint8_t* labels, int width, int height, cv::Mat tile) {
  const Palette& palette = class_palette();
  for (int y = 0; y < height; ++y) {
    const uint8_t* row = labels + int64_t(y) * width;
    put_row_2x(tile, y, width, [&](int x) { return palette[row[x]]; });
  }
}

}  // namespace mmism::io
