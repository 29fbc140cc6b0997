// libFuzzer target: arbitrary bytes as an image file of a frame (PNG or JPEG). decode_image
// refuses sizes above the pixel cap from the header, before decoding, and wraps every OpenCV
// failure in a FrameError; a decoded image has the header's size.
#include <opencv2/imgproc.hpp>

#include <cstddef>
#include <cstdint>
#include <string>

#include "src/io/image_read.h"
#include "src/io/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // A small cap keeps each input's memory bounded under ASan; the check is the same at any cap.
  mmism::io::set_max_image_pixels(1 << 20);
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const cv::Mat m = mmism::io::decode_image(bytes, "fuzz.png", "image");
    mmism::io::ImageHeader h;
    if (!mmism::io::read_image_header(data, size, &h) || m.cols != h.width || m.rows != h.height)
      __builtin_trap();
    if (m.type() == CV_8UC3 || m.type() == CV_8UC4) {  // the RGB path of load_frame
      cv::Mat rgb, out;
      cv::cvtColor(m, rgb, m.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
      cv::resize(rgb, out, cv::Size(64, 48), 0, 0, cv::INTER_AREA);
    }
  } catch (const mmism::io::FrameError&) {
  }
  return 0;
}
