// Reading one frame: RGB, 16-bit depth, optional confidence, .pincam intrinsics, pose; resizing
// to the model's input size with K scaled to match.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "src/io/file_probe.h"
#include "src/io/image_read.h"
#include "src/io/scene.h"

namespace mmism::io {
namespace fs = std::filesystem;
namespace {

std::string describe(const cv::Mat& m) {
  const int d = m.depth();
  const char* bits = d == CV_8U ? "8-bit" : d == CV_16U ? "16-bit" : d == CV_8S ? "8-bit signed"
                     : d == CV_16S ? "16-bit signed" : d == CV_32F ? "32-bit float" : "other";
  return std::string(bits) + " " + std::to_string(m.channels()) + "-channel";
}

cv::Mat read_image(const std::string& path, const char* what) {
  return decode_image(read_file_bytes(path, what), path, what);
}

// Shrinking uses INTER_AREA (no aliasing), enlarging bilinear (docs/model.md §0).
cv::Mat resize_image(const cv::Mat& m, int w, int h) {
  if (m.cols == w && m.rows == h) return m;
  const bool shrink = w <= m.cols && h <= m.rows;
  cv::Mat out;
  cv::resize(m, out, cv::Size(w, h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

// Label-like maps (depth, confidence) must not be blended: nearest neighbour with pixel-centre
// alignment, source index floor((x + 0.5)·src/dst) (PIL's rule; at exact ties such as a 2x
// shrink it takes the second pixel — OpenCV's INTER_NEAREST_EXACT takes the first, so it is
// written out here to match src/eval's resize of predictions).
template <class T>
cv::Mat resize_nearest(const cv::Mat& m, int w, int h) {
  if (m.cols == w && m.rows == h) return m;
  cv::Mat out(h, w, m.type());
  for (int y = 0; y < h; ++y) {
    const int sy = std::min(m.rows - 1, static_cast<int>(std::floor((y + 0.5) * m.rows / h)));
    const T* src = m.ptr<T>(sy);
    T* dst = out.ptr<T>(y);
    for (int x = 0; x < w; ++x)
      dst[x] = src[std::min(m.cols - 1, static_cast<int>(std::floor((x + 0.5) * m.cols / w)))];
  }
  return out;
}

// The pixels of an image of element type T, row after row with the channels interleaved
// (cv::Mat rows may be padded; these are not).
template <class T>
std::vector<T> contiguous_pixels(const cv::Mat& m) {
  const size_t row = static_cast<size_t>(m.cols) * m.channels();
  std::vector<T> v(row * m.rows);
  for (int r = 0; r < m.rows; ++r) std::copy(m.ptr<T>(r), m.ptr<T>(r) + row, v.data() + r * row);
  return v;
}

}  // namespace

Intrinsics parse_pincam_file(const std::string& path) {
  return parse_pincam_text(read_file_bytes(path, "intrinsics file"), path);
}

Intrinsics parse_pincam_text(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0')
      throw FrameError(path + ": not a number in intrinsics: '" + tok + "'");
    v.push_back(x);
  }
  if (v.size() != 6)
    throw FrameError(path + ": expected 6 numbers (width height fx fy cx cy), found " +
                     std::to_string(v.size()));
  for (double x : v)
    if (!std::isfinite(x)) throw FrameError(path + ": NaN or infinite value in intrinsics");
  if (v[0] < 1 || v[1] < 1 || v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]))
    throw FrameError(path + ": width and height must be positive integers");
  if (v[2] <= 0 || v[3] <= 0) throw FrameError(path + ": focal lengths must be positive");
  // Bounds of a real camera that keep K finite in float32 after scaling: images up to 2^16
  // pixels a side, |fx|, |fy|, |cx|, |cy| up to 1e6 pixels (a 0.1 degree field of view at 1920).
  if (v[0] > 65536 || v[1] > 65536)
    throw FrameError(path + ": image size " + std::to_string(v[0]) + "x" + std::to_string(v[1]) +
                     " in intrinsics exceeds 65536");
  for (int i = 2; i < 6; ++i)
    if (std::fabs(v[i]) > 1e6)
      throw FrameError(path + ": intrinsics value " + std::to_string(v[i]) + " out of range (|value| <= 1e6)");
  Intrinsics k;
  k.width = static_cast<int>(v[0]);
  k.height = static_cast<int>(v[1]);
  k.fx = v[2];
  k.fy = v[3];
  k.cx = v[4];
  k.cy = v[5];
  k.path = path;
  return k;
}

Intrinsics read_pincam(const Scene& scene, const FrameRef& f) {
  long long ms = 0;
  if (!parse_timestamp_ms(f.ts, &ms)) ms = std::llround(f.time * 1000.0);
  // tenFpsDataLoader.py: the frame's own ts, else ts-0.001, else ts+0.001 (as 3-decimal strings).
  const std::string candidates[3] = {f.ts, format_timestamp_ms(ms - 1), format_timestamp_ms(ms + 1)};
  for (const auto& ts : candidates) {
    FrameRef g = f;
    g.ts = ts;
    const std::string p = frame_path(scene, g, "lowres_wide_intrinsics", ".pincam");
    if (file_present(p, "intrinsics file")) return parse_pincam_file(p);
  }
  throw FrameError(frame_path(scene, f, "lowres_wide_intrinsics", ".pincam") +
                   ": missing intrinsics (also tried ts-0.001 and ts+0.001)");
}

namespace {

// The pixels (row after row) and size of a single-channel image of element type T (OpenCV
// type cv_type); another type is `problem`, naming what the file holds and what is `expected`.
template <class T>
std::vector<T> read_plane(const std::string& path, const char* what, int cv_type, const char* problem,
                          const char* expected, int* width, int* height) {
  const cv::Mat m = read_image(path, what);
  if (m.type() != cv_type)
    throw FrameError(path + ": " + problem + ": " + describe(m) + ", expected " + expected);
  *width = m.cols;
  *height = m.rows;
  return contiguous_pixels<T>(m);
}

}  // namespace

DepthMM read_depth_png_mm(const std::string& path) {
  DepthMM d;
  d.mm = read_plane<uint16_t>(path, "depth image", CV_16UC1, "wrong bit depth for a depth image",
                              "16-bit single-channel (millimetres)", &d.width, &d.height);
  return d;
}

Gray8 read_gray8_png(const std::string& path) {
  Gray8 g;
  g.data = read_plane<uint8_t>(path, "8-bit image", CV_8UC1, "wrong format", "8-bit single-channel",
                               &g.width, &g.height);
  return g;
}

LoadedFrame load_frame(const Scene& scene, const FrameRef& f, const Trajectory& traj, int width,
                       int height, bool allow_missing_pose, bool read_confidence) {
  if (width < 1 || height < 1)
    throw FrameError(f.rgb_path + ": requested size " + std::to_string(width) + "x" +
                     std::to_string(height) + " is not positive");
  LoadedFrame out;
  out.image_id = scene.video_id + "_" + f.ts;
  out.width = width;
  out.height = height;

  // RGB: 8-bit, 3 channels (an alpha channel is dropped), stored BGR by OpenCV.
  const std::string rgb_path = f.rgb_path.empty() ? frame_path(scene, f, "lowres_wide", ".png") : f.rgb_path;
  cv::Mat bgr = read_image(rgb_path, "RGB image");
  if (bgr.type() != CV_8UC3 && bgr.type() != CV_8UC4)
    throw FrameError(rgb_path + ": wrong format for an RGB image: " + describe(bgr) +
                     ", expected 8-bit 3-channel");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, bgr.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
  out.rgb = contiguous_pixels<uint8_t>(resize_image(rgb, width, height));

  // K refers to the .pincam's own width x height. Scaling maps pixel centres onto pixel centres
  // (centres at integer coordinates, docs/model.md §0): u' + 0.5 = (u + 0.5)·s, hence
  // cx' = (cx + 0.5)·sx − 0.5 and fx' = fx·sx — the same geometry as cv::resize's sampling.
  const Intrinsics k = read_pincam(scene, f);
  const double sx = static_cast<double>(width) / k.width, sy = static_cast<double>(height) / k.height;
  out.fx = static_cast<float>(k.fx * sx);
  out.fy = static_cast<float>(k.fy * sy);
  out.cx = static_cast<float>((k.cx + 0.5) * sx - 0.5);
  out.cy = static_cast<float>((k.cy + 0.5) * sy - 0.5);

  const std::string depth_path = frame_path(scene, f, "lowres_depth", ".png");
  if (file_present(depth_path, "depth image")) {
    DepthMM d = read_depth_png_mm(depth_path);
    cv::Mat dm(d.height, d.width, CV_16UC1, d.mm.data());
    cv::Mat dr = resize_nearest<uint16_t>(dm, width, height);
    out.depth.resize(static_cast<size_t>(width) * height);
    for (int r = 0; r < height; ++r) {
      const uint16_t* src = dr.ptr<uint16_t>(r);
      float* dst = out.depth.data() + static_cast<size_t>(r) * width;
      for (int c = 0; c < width; ++c) dst[c] = static_cast<float>(src[c]) / 1000.0f;
    }
  }

  if (read_confidence) {
    const std::string conf_path = frame_path(scene, f, "confidence", ".png");
    if (file_present(conf_path, "confidence image")) {
      Gray8 g = read_gray8_png(conf_path);
      cv::Mat cm(g.height, g.width, CV_8UC1, g.data.data());
      out.confidence = contiguous_pixels<uint8_t>(resize_nearest<uint8_t>(cm, width, height));
    }
  }

  out.pose = traj.lookup(f.time);
  // Boxes of a pose-less frame would land in camera coordinates beside world-frame ones.
  if (!out.pose.valid && !traj.empty()) {
    if (!allow_missing_pose)
      throw FrameError(traj.path() + ": no pose within 0.005 s of the frame at ts " + f.ts + " (" +
                       std::to_string(traj.size()) +
                       " poses in the file; --allow-missing-pose runs it in camera coordinates)");
    out.pose_missing = true;
  }
  return out;
}

}  // namespace mmism::io
