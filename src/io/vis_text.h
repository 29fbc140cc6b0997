// Outlined text for the panel (vis_panel.cpp): a 1-px anti-aliased Hershey stroke over a 3-px
// black one, readable on any background. cv::putText rasterises the 3-px stroke ~13x slower than
// the 1-px one (every segment becomes a filled polygon with two round caps), and the panel has
// some 40 labels, so each glyph's outline is rasterised once per thread — by cv::putText, at the
// exact sub-pixel position it has in the string — and then composed from that mask.
// OpenCV types: for src/io only.
#pragma once
#include <string>

#include <opencv2/core.hpp>

namespace mmism::io {

// Draws on a CV_8UC3 image what these two calls draw, up to rounding (a few levels on the
// outline's anti-aliased edge, where putText rounds after every overlapping segment):
//   cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, black, 3, cv::LINE_AA);
//   cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
// Text with other than printable ASCII is drawn by exactly those two calls.
void put_outlined_text(cv::Mat& img, const std::string& text, cv::Point org, double scale,
                       const cv::Scalar& colour);

}  // namespace mmism::io
