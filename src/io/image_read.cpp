// Image header parsing (PNG IHDR, JPEG SOFn) and guarded decoding: see image_read.h.
#include "src/io/image_read.h"

#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <cstring>

#include "src/io/file_probe.h"
#include "src/io/scene.h"

namespace mmism::io {
namespace {

std::atomic<long long> g_max_pixels{kDefaultMaxImagePixels};

uint32_t be32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3];
}
uint32_t be16(const uint8_t* p) { return (uint32_t(p[0]) << 8) | p[1]; }

bool png_header(const uint8_t* d, size_t n, ImageHeader* out) {
  static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  // signature, chunk length, "IHDR", width, height
  if (n < 24 || std::memcmp(d, sig, 8) != 0 || std::memcmp(d + 12, "IHDR", 4) != 0) return false;
  out->format = "PNG";
  out->width = be32(d + 16);
  out->height = be32(d + 20);
  return true;
}

// Walks the marker segments up to the first start-of-frame (SOF0..SOF15 except DHT C4,
// JPG C8 and DAC CC), whose payload is precision, height, width.
bool jpeg_header(const uint8_t* d, size_t n, ImageHeader* out) {
  if (n < 4 || d[0] != 0xFF || d[1] != 0xD8) return false;
  size_t i = 2;
  while (i + 4 <= n) {
    if (d[i] != 0xFF) return false;
    const uint8_t m = d[i + 1];
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) {  // markers without a length
      i += 2;
      continue;
    }
    if (m == 0xD9 || m == 0xDA) return false;  // end of image / scan data before any SOF
    const size_t len = be16(d + i + 2);
    if (len < 2) return false;
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      if (len < 7 || i + 2 + 7 > n) return false;
      out->format = "JPEG";
      out->height = be16(d + i + 5);
      out->width = be16(d + i + 7);
      return true;
    }
    i += 2 + len;
  }
  return false;
}

}  // namespace

void set_max_image_pixels(long long pixels) { g_max_pixels = pixels > 0 ? pixels : kDefaultMaxImagePixels; }
long long max_image_pixels() { return g_max_pixels; }

bool read_image_header(const uint8_t* data, size_t size, ImageHeader* out) {
  return png_header(data, size, out) || jpeg_header(data, size, out);
}

cv::Mat decode_image(const std::string& bytes, const std::string& path, const char* what) {
  if (bytes.size() > (1u << 30))
    throw FrameError(path + ": " + what + " file of " + std::to_string(bytes.size()) + " bytes is too large");
  ImageHeader h;
  const auto* d = reinterpret_cast<const uint8_t*>(bytes.data());
  if (!read_image_header(d, bytes.size(), &h))
    throw FrameError(path + ": cannot decode " + what + " (corrupt or not an image: no PNG or JPEG header)");
  const long long cap = max_image_pixels();
  if (h.width < 1 || h.height < 1 || h.width > cap / h.height)  // w·h > cap without overflow
    throw FrameError(path + ": " + what + " header says " + std::to_string(h.width) + "x" +
                     std::to_string(h.height) + " (" + h.format + "), beyond the limit of " +
                     std::to_string(cap) + " pixels (not decoded; raise --max-image-pixels)");
  cv::Mat m;
  try {
    m = cv::imdecode(cv::_InputArray(d, static_cast<int>(bytes.size())), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw FrameError(path + ": cannot decode " + what + ": " + e.what());
  }
  if (m.empty()) throw FrameError(path + ": cannot decode " + what + " (corrupt or not an image)");
  if (m.cols != h.width || m.rows != h.height)
    throw FrameError(path + ": " + what + " header says " + std::to_string(h.width) + "x" +
                     std::to_string(h.height) + " but it decodes to " + std::to_string(m.cols) + "x" +
                     std::to_string(m.rows));
  return m;
}

void check_image_file(const std::string& path, int width, int height) {
  const cv::Mat m = decode_image(read_file_bytes(path, "image"), path, "image");
  if (width > 0 && (m.cols != width || m.rows != height))
    throw FrameError(path + ": image is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     ", expected " + std::to_string(width) + "x" + std::to_string(height));
}

}  // namespace mmism::io
