// Decoding an input image with its size checked from the PNG IHDR / JPEG SOF header before
// any pixel is decoded (a 30000x30000 PNG of a few MB would otherwise take gigabytes), and
// every OpenCV exception turned into a FrameError naming the file. Used by scene_frame.cpp
// and the frame fuzz target.
#pragma once
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

namespace mmism::io {

struct ImageHeader {
  const char* format = "";  // "PNG" or "JPEG"
  int64_t width = 0, height = 0;
};
// False when the bytes are neither a PNG (signature + IHDR) nor a JPEG with a SOFn marker.
bool read_image_header(const uint8_t* data, size_t size, ImageHeader* out);

// The image in `bytes` (the file at `path`), IMREAD_UNCHANGED. Throws FrameError naming path
// and `what` for unknown formats, sizes above max_image_pixels() and decoding failures.
cv::Mat decode_image(const std::string& bytes, const std::string& path, const char* what);

}  // namespace mmism::io
