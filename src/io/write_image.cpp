// PNG writers for depth (uint16 mm) and labels (uint8), encoded in memory then written atomically.
#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "src/io/write.h"

namespace mmism::io {

namespace {
// No compression level given: then OpenCV (4.6) filters every row with SUB alone instead of
// letting libpng try all five filters per row, which cost more than the compression itself
// (docs/interfaces.md "Outputs"). Measured on 256x192 outputs of the 80-frame scene: depth
// (16 bit, Huffman coding only) 1.7 -> 1.0 ms for 46.5 -> 54.3 KB, labels (run-length matching)
// 0.47 -> 0.22 ms for 1.0 -> 1.4 KB.
void write_png(const std::string& path, const cv::Mat& m, int strategy, Durability durability) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", m, buf, {cv::IMWRITE_PNG_STRATEGY, strategy}))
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
      // double(mm) + 0.5 is exact, so the truncation rounds as std::lround does.
      row[x] = !(mm > 0.f) ? 0 : mm >= 65535.f ? 65535 : static_cast<uint16_t>(double(mm) + 0.5);
    }
  }
  write_png(path, m, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, durability);
}

void write_labels_png(const std::string& path, const uint8_t* labels, int width, int height,
                      Durability durability) {
  cv::Mat m(height, width, CV_8UC1, const_cast<uint8_t*>(labels));
  write_png(path, m, cv::IMWRITE_PNG_STRATEGY_RLE, durability);
}

}  // namespace mmism::io
