// PNG writers for depth (uint16 mm) and labels (uint8), encoded in memory then written atomically.
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "src/io/write.h"

namespace mmism::io {

namespace {
void write_png(const std::string& path, const cv::Mat& m, Durability durability) {
  std::vector<uchar> buf;
  // Compression 1: these files are many and small; level 1 is ~3x faster than the default.
  // Run-length matching: measured on 256x192 outputs, depth encodes in 1.8 instead of 2.3 ms
  // at a 4 % smaller size, and labels to 1.1 instead of 1.5 KB at the same speed.
  if (!cv::imencode(".png", m, buf,
                    {cv::IMWRITE_PNG_COMPRESSION, 1, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE}))
    throw std::runtime_error(path + ": PNG encoding failed");
  write_file_atomic(path, std::string(buf.begin(), buf.end()), durability);
}
}  // namespace

void set_image_threads(int threads) { cv::setNumThreads(threads); }

void write_depth_png(const std::string& path, const float* metres, int width, int height,
                     Durability durability) {
  cv::Mat m(height, width, CV_16UC1);
  for (int y = 0; y < height; ++y) {
    uint16_t* row = m.ptr<uint16_t>(y);
    for (int x = 0; x < width; ++x) {
      float v = metres[int64_t(y) * width + x];
      float mm = v * 1000.f;
      row[x] = !(mm > 0.f) ? 0 : mm >= 65535.f ? 65535 : static_cast<uint16_t>(std::lround(mm));
    }
  }
  write_png(path, m, durability);
}

void write_labels_png(const std::string& path, const uint8_t* labels, int width, int height,
                      Durability durability) {
  cv::Mat m(height, width, CV_8UC1, const_cast<uint8_t*>(labels));
  write_png(path, m, durability);
}

}  // namespace mmism::io
