// The `mmism run` panel (src/io/vis_panel.cpp) on a synthetic 256x192 frame with depth, labels,
// 3 people and 10 boxes: the whole render_panel_jpg, and OpenCV's JPEG encoding of a panel-sized
// image alone for comparison. The panel is drawn by the writer thread beside the model's two
// threads, so its CPU time is what a run with panels pays per frame (docs/performance.md). OpenCV
// runs on one thread, as in `mmism run` (io::set_image_threads).
// Run: build/tools/bench/bench_panel
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "src/io/vis.h"
#include "src/io/write.h"

namespace mmism {
namespace {

constexpr int kW = 256, kH = 192;

struct Frame {
  std::vector<uint8_t> rgb = std::vector<uint8_t>(size_t(kW) * kH * 3);
  std::vector<float> depth = std::vector<float>(size_t(kW) * kH);
  std::vector<uint8_t> labels = std::vector<uint8_t>(size_t(kW) * kH);
  std::vector<Person> people;
  std::vector<Box3D> boxes;
  std::vector<std::string> det_names = {"cabinet", "bed", "chair", "sofa", "table", "door",
                                        "window", "bookshelf", "picture", "counter"};
  io::PanelInput input;

  Frame() {
    std::mt19937 rng(1);
    std::uniform_int_distribution<int> u8(0, 255);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const size_t i = size_t(y) * kW + x;
        for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = uint8_t((x + y * c + u8(rng) / 8) & 255);
        depth[i] = 1.0f + 3.0f * float(y) / kH + 0.3f * std::sin(x * 0.05f);
        labels[i] = uint8_t((x / 40 + (y / 48) * 7) % 12);
      }
    for (int p = 0; p < 3; ++p) {
      Person q;
      q.x1 = 20.f + 70 * p, q.y1 = 30, q.x2 = q.x1 + 50, q.y2 = 170, q.score = 0.8f;
      for (int k = 0; k < 17; ++k) q.keypoints[k] = {q.x1 + 5.f + 2 * k, 35.f + 8 * k, 0.9f};
      people.push_back(q);
    }
    for (int b = 0; b < 10; ++b) {
      Box3D x;
      x.label = b;
      x.score = 0.9f - 0.05f * b;
      x.centroid = {-1.5 + 0.3 * b, 0.5, 2.0 + 0.2 * b};
      x.axes = {1, 0, 0, 0, 1, 0, 0, 0, 1};
      x.lengths = {0.6, 0.8, 0.5};
      boxes.push_back(x);
    }
    input.rgb = rgb.data();
    input.width = kW, input.height = kH;
    input.depth = depth.data();
    input.labels = labels.data();
    input.people = &people;
    input.boxes = &boxes;
    input.det_class_names = &det_names;
    input.fx = input.fy = 211.5f, input.cx = 127.5f, input.cy = 95.5f;
    input.has_pose = true;
    input.pose = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    input.title = "41000001_305.244";
  }
};

// $MMISM_PANEL_OUT=path.jpg also writes the panel it times, to look at.
void BM_Panel(benchmark::State& st) {
  const Frame f;
  if (const char* out = std::getenv("MMISM_PANEL_OUT")) {
    std::ofstream(out, std::ios::binary) << io::render_panel_jpg(f.input);
  }
  for (auto _ : st) benchmark::DoNotOptimize(io::render_panel_jpg(f.input));
}
BENCHMARK(BM_Panel)->Unit(benchmark::kMillisecond);

void BM_JpegEncodePanelSize(benchmark::State& st) {
  const Frame f;
  cv::Mat panel(kH * 4, kW * 4, CV_8UC3);
  cv::randu(panel, 0, 255);
  cv::GaussianBlur(panel, panel, {9, 9}, 3);  // photo-like content, not noise
  std::vector<uchar> buf;
  for (auto _ : st) cv::imencode(".jpg", panel, buf, {cv::IMWRITE_JPEG_QUALITY, 85});
}
BENCHMARK(BM_JpegEncodePanelSize)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mmism

int main(int argc, char** argv) {
  mmism::io::set_image_threads(1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
