// The four-tile panel of vis.h. Boxes are drawn from their world fields (corners =
// R^T (+-l/2) + centroid) projected through the frame's pose; without a pose the model's default
// camera->world rotation (docs/model.md §8.2) is used, as the 3D branch does.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "src/io/vis.h"
#include "src/io/write.h"

namespace mmism::io {

namespace {

constexpr int kScale = 2;

// COCO-17 skeleton (CenterNet's edges).
const int kEdges[][2] = {{0, 1},  {0, 2},   {1, 3},   {2, 4},   {3, 5},   {4, 6},
                         {5, 6},  {5, 7},   {7, 9},   {6, 8},   {8, 10},  {5, 11},
                         {6, 12}, {11, 12}, {11, 13}, {13, 15}, {12, 14}, {14, 16}};

// A fixed, well-spread palette: golden-ratio hue steps, full value (BGR), made once.
const std::array<cv::Vec3b, 256>& palette() {
  static const std::array<cv::Vec3b, 256> p = [] {
    std::array<cv::Vec3b, 256> out{};
    cv::Mat hsv(1, 256, CV_8UC3), bgr;
    for (int k = 0; k < 256; ++k)
      hsv.at<cv::Vec3b>(0, k) = cv::Vec3b(uchar(std::fmod(k * 0.618033988749895, 1.0) * 180.0), 200, 255);
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    for (int k = 0; k < 256; ++k) out[k] = bgr.at<cv::Vec3b>(0, k);
    return out;
  }();
  return p;
}

cv::Scalar class_colour(int k) {
  const cv::Vec3b c = palette()[static_cast<size_t>(k) & 255];
  return cv::Scalar(c[0], c[1], c[2]);
}

std::array<double, 16> camera_to_world(const PanelInput& in) {
  if (in.has_pose) return in.pose;
  // Default R_cw = [[1,0,0],[0,0,1],[0,-1,0]], t = 0.
  return {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1};
}

void caption(cv::Mat& tile, const std::string& text) {
  cv::putText(tile, text, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(tile, text, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

cv::Mat rgb_tile(const PanelInput& in) {
  cv::Mat rgb(in.height, in.width, CV_8UC3, const_cast<uint8_t*>(in.rgb)), bgr, big;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::resize(bgr, big, {in.width * kScale, in.height * kScale}, 0, 0, cv::INTER_LINEAR);
  return big;
}

void draw_boxes(cv::Mat& tile, const PanelInput& in) {
  if (!in.boxes) return;
  const auto world_to_cam = invert_rigid(camera_to_world(in));
  for (const Box3D& b : *in.boxes) {
    cv::Scalar colour = class_colour(b.label);
    double cam[8][3];
    for (int k = 0; k < 8; ++k) {
      double s[3] = {(k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5};
      double w[3];
      for (int i = 0; i < 3; ++i) {
        w[i] = b.centroid[i];
        for (int a = 0; a < 3; ++a) w[i] += b.axes[a * 3 + i] * s[a] * b.lengths[a];
      }
      for (int i = 0; i < 3; ++i)
        cam[k][i] = world_to_cam[i * 4] * w[0] + world_to_cam[i * 4 + 1] * w[1] +
                    world_to_cam[i * 4 + 2] * w[2] + world_to_cam[i * 4 + 3];
    }
    auto project = [&](const double* p) {
      return cv::Point2d((in.fx * p[0] / p[2] + in.cx) * kScale, (in.fy * p[1] / p[2] + in.cy) * kScale);
    };
    constexpr double kNear = 0.05;
    for (int a = 0; a < 8; ++a)
      for (int bit = 1; bit < 8; bit <<= 1) {
        int c = a | bit;
        if (c == a) continue;
        double p[3], q[3];
        std::copy(cam[a], cam[a] + 3, p);
        std::copy(cam[c], cam[c] + 3, q);
        if (p[2] < kNear && q[2] < kNear) continue;
        // Clip the edge at the near plane so boxes around the camera still draw sensibly.
        if (p[2] < kNear || q[2] < kNear) {
          double* behind = p[2] < kNear ? p : q;
          const double* front = p[2] < kNear ? q : p;
          double t = (kNear - front[2]) / (behind[2] - front[2]);
          for (int i = 0; i < 3; ++i) behind[i] = front[i] + t * (behind[i] - front[i]);
        }
        cv::Point2d uf = project(p), vf = project(q);
        auto clampi = [](double x) { return int(std::clamp(x, -1e5, 1e5)); };
        cv::Point u(clampi(uf.x), clampi(uf.y)), v(clampi(vf.x), clampi(vf.y));
        if (!cv::clipLine(cv::Rect(0, 0, tile.cols, tile.rows), u, v)) continue;
        cv::line(tile, u, v, colour, 2, cv::LINE_AA);
      }
    // Label at the top-front corner nearest the camera.
    int best = -1;
    for (int k = 0; k < 8; ++k)
      if (cam[k][2] > kNear && (best < 0 || cam[k][2] < cam[best][2])) best = k;
    if (best >= 0 && in.det_class_names && b.label >= 0 && size_t(b.label) < in.det_class_names->size()) {
      char txt[96];
      std::snprintf(txt, sizeof txt, "%s %.2f", (*in.det_class_names)[b.label].c_str(), b.score);
      cv::Point2d at = project(cam[best]);
      cv::putText(tile, txt, at, cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv::LINE_AA);
    }
  }
}

void draw_people(cv::Mat& tile, const PanelInput& in) {
  if (!in.people) return;
  for (const Person& p : *in.people) {
    cv::rectangle(tile, cv::Point2d(p.x1 * kScale, p.y1 * kScale), cv::Point2d(p.x2 * kScale, p.y2 * kScale),
                  cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
    for (const auto& e : kEdges) {
      const Keypoint &a = p.keypoints[e[0]], &b = p.keypoints[e[1]];
      cv::line(tile, cv::Point2d(a.x * kScale, a.y * kScale), cv::Point2d(b.x * kScale, b.y * kScale),
               cv::Scalar(255, 128, 0), 2, cv::LINE_AA);
    }
    for (const Keypoint& k : p.keypoints)
      cv::circle(tile, cv::Point2d(k.x * kScale, k.y * kScale), 3, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
  }
}

cv::Mat blank_tile(const PanelInput& in, const std::string& note) {
  cv::Mat t(in.height * kScale, in.width * kScale, CV_8UC3, cv::Scalar(64, 64, 64));
  cv::putText(t, note, {20, t.rows / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(200, 200, 200), 1, cv::LINE_AA);
  return t;
}

cv::Mat depth_tile(const PanelInput& in) {
  if (!in.depth) return blank_tile(in, "no depth (task depth/det not run)");
  cv::Mat grey(in.height, in.width, CV_8UC1), colour, big;
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      float d = in.depth[int64_t(y) * in.width + x];
      float t = std::isfinite(d) ? std::clamp(d / in.max_depth, 0.f, 1.f) : 0.f;
      grey.at<uint8_t>(y, x) = static_cast<uint8_t>(std::lround(255.f * (1.f - t)));  // near = warm
    }
  cv::applyColorMap(grey, colour, cv::COLORMAP_TURBO);
  cv::resize(colour, big, {in.width * kScale, in.height * kScale}, 0, 0, cv::INTER_NEAREST);
  char txt[64];
  std::snprintf(txt, sizeof txt, "depth 0-%.0f m", in.max_depth);
  caption(big, txt);
  return big;
}

cv::Mat label_tile(const PanelInput& in, const cv::Mat& rgb_big) {
  if (!in.labels) return blank_tile(in, "no labels (task seg not run)");
  cv::Mat lab(in.height, in.width, CV_8UC3);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      lab.at<cv::Vec3b>(y, x) = palette()[in.labels[int64_t(y) * in.width + x]];
    }
  cv::Mat big, out;
  cv::resize(lab, big, {in.width * kScale, in.height * kScale}, 0, 0, cv::INTER_NEAREST);
  cv::addWeighted(rgb_big, 0.45, big, 0.55, 0, out);
  caption(out, "labels");
  return out;
}

// Upright frame of docs/model.md §8.2: camera at the origin looking along +y, z up.
cv::Mat bev_tile(const PanelInput& in) {
  const int W = in.width * kScale, H = in.height * kScale;
  cv::Mat t(H, W, CV_8UC3, cv::Scalar(24, 24, 24));
  const double ppm = (H - 20) / double(in.max_depth);  // pixels per metre
  auto to_px = [&](double x, double y) { return cv::Point2d(W / 2.0 + x * ppm, H - 10 - y * ppm); };
  const auto T = camera_to_world(in);
  const double fx_w = T[2], fy_w = T[6];  // R_cw [0,0,1]
  const double heading = std::atan2(fy_w, fx_w), zrot = M_PI / 2 - heading;
  const double c = std::cos(zrot), s = std::sin(zrot);
  auto upright = [&](double wx, double wy, double wz, double& ux, double& uy, double& uz) {
    double x = wx - T[3], y = wy - T[7];
    ux = c * x - s * y;
    uy = s * x + c * y;
    uz = wz;
  };
  for (int r = 1; r <= int(in.max_depth); ++r)
    cv::circle(t, to_px(0, 0), int(r * ppm), cv::Scalar(48, 48, 48), 1, cv::LINE_AA);
  if (in.depth) {
    std::vector<float> xyz;
    std::vector<uint8_t> rgb;
    cloud_from_depth(in.depth, in.rgb, in.width, in.height, in.fx, in.fy, in.cx, in.cy, &T, in.min_depth,
                     in.max_depth, 2, xyz, rgb);
    for (size_t i = 0; i < xyz.size() / 3; ++i) {
      double ux, uy, uz;
      upright(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], ux, uy, uz);
      cv::Point p = to_px(ux, uy);
      if (p.x < 0 || p.y < 0 || p.x + 1 >= W || p.y + 1 >= H) continue;
      const cv::Vec3b c(rgb[3 * i + 2], rgb[3 * i + 1], rgb[3 * i]);
      t.at<cv::Vec3b>(p) = t.at<cv::Vec3b>(p.y, p.x + 1) = t.at<cv::Vec3b>(p.y + 1, p.x) =
          t.at<cv::Vec3b>(p.y + 1, p.x + 1) = c;  // 2x2 dots: visible after JPEG
    }
  }
  // Camera field of view.
  const double half = std::atan2(in.width / 2.0, in.fx);
  cv::line(t, to_px(0, 0), to_px(in.max_depth * std::sin(half), in.max_depth * std::cos(half)),
           cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  cv::line(t, to_px(0, 0), to_px(-in.max_depth * std::sin(half), in.max_depth * std::cos(half)),
           cv::Scalar(120, 120, 120), 1, cv::LINE_AA);
  if (in.boxes) {
    for (const Box3D& b : *in.boxes) {
      const double ch = std::cos(b.heading), sh = std::sin(b.heading);
      std::vector<cv::Point> poly;
      for (auto [a, bb] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}) {
        double lx = a * b.size[0] / 2, ly = bb * b.size[1] / 2;
        poly.push_back(to_px(b.center[0] + ch * lx - sh * ly, b.center[1] + sh * lx + ch * ly));
      }
      cv::polylines(t, poly, true, class_colour(b.label), 2, cv::LINE_AA);
    }
  }
  caption(t, "bird's-eye view (upright frame)");
  return t;
}

}  // namespace

std::string render_panel_jpg(const PanelInput& in, int quality) {
  if (!in.rgb || in.width <= 0 || in.height <= 0) throw std::runtime_error("panel: no image");
  cv::Mat rgb_big = rgb_tile(in);
  cv::Mat first = rgb_big.clone();
  draw_boxes(first, in);
  draw_people(first, in);
  caption(first, in.title.empty() ? std::string("rgb") : in.title);
  cv::Mat top, bottom, panel;
  cv::hconcat(first, depth_tile(in), top);
  cv::hconcat(label_tile(in, rgb_big), bev_tile(in), bottom);
  cv::vconcat(top, bottom, panel);
  std::vector<uchar> buf;
  if (!cv::imencode(".jpg", panel, buf, {cv::IMWRITE_JPEG_QUALITY, quality}))
    throw std::runtime_error("panel: JPEG encoding failed");
  return std::string(buf.begin(), buf.end());
}

void write_panel_jpg(const std::string& path, const PanelInput& in) {
  write_file_atomic(path, render_panel_jpg(in));
}

}  // namespace mmism::io
