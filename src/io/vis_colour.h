// The panel's colour maps (vis_panel.cpp), written straight into a tile at twice the input size:
// per input row, one look-up per pixel, each colour stored into a 2 x 2 block. The same pixels
// as colouring the input with cv::applyColorMap / a per-pixel palette and enlarging it with
// cv::resize(INTER_NEAREST), without the two input-size temporaries and the per-pixel Mat
// access. OpenCV types: for src/io only.
#pragma once
#include <array>
#include <cstdint>

#include <opencv2/core.hpp>

namespace mmism::io {

using Palette = std::array<cv::Vec3b, 256>;  // BGR

const Palette& class_palette();  // golden-ratio hue steps, one colour per class index
const Palette& turbo_palette();  // cv::COLORMAP_TURBO

// Depth d (valid: finite and > 0) as a turbo level over [lo, hi]: near = 255 (warm).
uint8_t depth_level(float d, float lo, float hi);

// tile (CV_8UC3, 2*width x 2*height, may be a view): turbo colours of depth_level, black where
// the depth is not valid.
void depth_colours_2x(const float* depth, int width, int height, float lo, float hi, cv::Mat tile);
// tile: class_palette colours of the labels.
void class_colours_2x(const uint8_t* labels, int width, int height, cv::Mat tile);

}  // namespace mmism::io
