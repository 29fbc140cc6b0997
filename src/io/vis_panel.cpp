// The four-tile panel of vis.h. Boxes are drawn from their world fields (corners =
// R^T (+-l/2) + centroid) projected through the frame's pose; without a pose the model's default
// camera->world rotation (docs/model.md §8.2) is used, as the 3D branch does.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "src/io/vis.h"
#include "src/io/vis_colour.h"
#include "src/io/vis_text.h"
#include "src/io/write.h"

namespace mmism::io {

namespace {

constexpr int kScale = 2;

// The panel and its temporaries, per thread and reused from frame to frame: a fresh
// multi-megabyte cv::Mat per tile costs its page faults on first touch (about 9 us per 4 KiB
// page on some machines), which took more time than the drawing. Tiles are views into `panel`.
struct Canvas {
  cv::Mat panel;  // 2 x 2 tiles
  cv::Mat bgr;    // the input in OpenCV's channel order
  std::vector<uchar> jpg;
};

Canvas& canvas() {
  thread_local Canvas c;
  return c;
}

// COCO-17 skeleton (CenterNet's edges).
const int kEdges[][2] = {{0, 1},  {0, 2},   {1, 3},   {2, 4},   {3, 5},   {4, 6},
                         {5, 6},  {5, 7},   {7, 9},   {6, 8},   {8, 10},  {5, 11},
                         {6, 12}, {11, 12}, {11, 13}, {13, 15}, {12, 14}, {14, 16}};

cv::Scalar class_colour(int k) {
  const cv::Vec3b c = class_palette()[static_cast<size_t>(k) & 255];
  return cv::Scalar(c[0], c[1], c[2]);
}

std::array<double, 16> camera_to_world(const PanelInput& in) {
  if (in.has_pose) return in.pose;
  // Default R_cw = [[1,0,0],[0,0,1],[0,-1,0]], t = 0.
  return {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1};
}

// Text with a dark outline, readable on any background.
// Shifted left where it would run off the tile's right edge (detections at the image border).
void label(cv::Mat& tile, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour) {
  int base = 0;
  const int w = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 3, &base).width;
  at.x = std::max(2, std::min(at.x, tile.cols - w - 2));
  put_outlined_text(tile, text, at, scale, colour);
}

void caption(cv::Mat& tile, const std::string& text) { label(tile, text, {6, 18}, 0.5, cv::Scalar(255, 255, 255)); }

void stamp_random(cv::Mat& tile) {
  const std::string text = "RANDOM WEIGHTS";
  int base = 0;
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.7, 2, &base);
  const cv::Point at(tile.cols - sz.width - 8, tile.rows - 10);
  cv::rectangle(tile, at + cv::Point(-4, base), at + cv::Point(sz.width + 4, -sz.height - 4), cv::Scalar(0, 0, 160), -1);
  cv::putText(tile, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
}

// Indices of the items scoring at least min_score, best first, at most max_count.
template <class T>
std::vector<size_t> best(const std::vector<T>* items, float min_score, int max_count) {
  std::vector<size_t> idx;
  if (!items) return idx;
  for (size_t i = 0; i < items->size(); ++i)
    if ((*items)[i].score >= min_score) idx.push_back(i);
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return (*items)[a].score > (*items)[b].score; });
  if (static_cast<int>(idx.size()) > max_count) idx.resize(std::max(0, max_count));
  return idx;
}

// The 8 world corners of a box (corner k: bit 0/1/2 = -/+ half length along axis 0/1/2).
std::array<std::array<double, 3>, 8> box_corners(const Box3D& b) {
  std::array<std::array<double, 3>, 8> w{};
  for (int k = 0; k < 8; ++k) {
    const double s[3] = {(k & 1) ? 0.5 : -0.5, (k & 2) ? 0.5 : -0.5, (k & 4) ? 0.5 : -0.5};
    for (int i = 0; i < 3; ++i) {
      w[k][i] = b.centroid[i];
      for (int a = 0; a < 3; ++a) w[k][i] += b.axes[a * 3 + i] * s[a] * b.lengths[a];
    }
  }
  return w;
}

// Writes every pixel of `tile` (a view of the panel, tile-sized; so do the other *_tile).
void rgb_tile(const PanelInput& in, Canvas& c, cv::Mat tile) {
  cv::Mat rgb(in.height, in.width, CV_8UC3, const_cast<uint8_t*>(in.rgb));
  cv::cvtColor(rgb, c.bgr, cv::COLOR_RGB2BGR);
  cv::resize(c.bgr, tile, tile.size(), 0, 0, cv::INTER_LINEAR);
}

void draw_boxes(cv::Mat& tile, const PanelInput& in) {
  const auto world_to_cam = invert_rigid(camera_to_world(in));
  for (size_t bi : best(in.boxes, in.min_score, in.max_boxes)) {
    const Box3D& b = (*in.boxes)[bi];
    cv::Scalar colour = class_colour(b.label);
    double cam[8][3];
    const auto w = box_corners(b);
    for (int k = 0; k < 8; ++k)
      for (int i = 0; i < 3; ++i)
        cam[k][i] = world_to_cam[i * 4] * w[k][0] + world_to_cam[i * 4 + 1] * w[k][1] +
                    world_to_cam[i * 4 + 2] * w[k][2] + world_to_cam[i * 4 + 3];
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
    int nearest = -1;
    for (int k = 0; k < 8; ++k)
      if (cam[k][2] > kNear && (nearest < 0 || cam[k][2] < cam[nearest][2])) nearest = k;
    if (nearest >= 0 && in.det_class_names && b.label >= 0 && size_t(b.label) < in.det_class_names->size()) {
      char txt[96];
      std::snprintf(txt, sizeof txt, "%s %.2f", (*in.det_class_names)[b.label].c_str(), b.score);
      const cv::Point2d at = project(cam[nearest]);
      int base = 0;
      const int w = cv::getTextSize(txt, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base).width;
      label(tile, txt,
            cv::Point(int(std::clamp(at.x, 2.0, std::max(2.0, tile.cols - w - 2.0))), int(std::clamp(at.y, 14.0, tile.rows - 4.0))),
            0.45, colour);
    }
  }
}

void draw_people(cv::Mat& tile, const PanelInput& in) {
  for (size_t pi : best(in.people, in.min_score, in.max_people)) {
    const Person& p = (*in.people)[pi];
    const cv::Scalar yellow(0, 255, 255);
    cv::rectangle(tile, cv::Point2d(p.x1 * kScale, p.y1 * kScale), cv::Point2d(p.x2 * kScale, p.y2 * kScale),
                  yellow, 1, cv::LINE_AA);
    char txt[48];
    std::snprintf(txt, sizeof txt, "person %.2f", p.score);
    label(tile, txt, cv::Point(int(p.x1 * kScale), int(std::max(12.f, p.y1 * kScale - 3))), 0.45, yellow);
    auto shown = [&](const Keypoint& k) { return k.score >= in.min_keypoint_score; };
    for (const auto& e : kEdges) {
      const Keypoint &a = p.keypoints[e[0]], &b = p.keypoints[e[1]];
      if (!shown(a) || !shown(b)) continue;
      cv::line(tile, cv::Point2d(a.x * kScale, a.y * kScale), cv::Point2d(b.x * kScale, b.y * kScale),
               cv::Scalar(255, 128, 0), 2, cv::LINE_AA);
    }
    for (const Keypoint& k : p.keypoints)
      if (shown(k)) cv::circle(tile, cv::Point2d(k.x * kScale, k.y * kScale), 3, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
  }
}

void blank_tile(cv::Mat tile, const std::string& note) {
  tile.setTo(cv::Scalar(64, 64, 64));
  cv::putText(tile, note, {20, tile.rows / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(200, 200, 200), 1,
              cv::LINE_AA);
}

void depth_tile(const PanelInput& in, cv::Mat big) {
  if (!in.depth) return blank_tile(big, "no depth (task depth/det not run)");
  const size_t n = static_cast<size_t>(in.width) * in.height;
  float lo = std::numeric_limits<float>::infinity(), hi = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::isfinite(in.depth[i]) && in.depth[i] > 0) {
      lo = std::min(lo, in.depth[i]);
      hi = std::max(hi, in.depth[i]);
    }
  if (!(hi > lo)) {  // no valid depth, or a flat frame
    lo = std::isfinite(lo) ? lo : 0.f;
    hi = lo + 1.f;
  }
  // near = warm (turbo's high end); invalid pixels black
  depth_colours_2x(in.depth, in.width, in.height, lo, hi, big);
  // Colour bar on the right: far at the top, near at the bottom.
  const int bx = big.cols - 30, by0 = 40, by1 = big.rows - 40;
  const cv::Mat bar = big(cv::Rect(bx, by0, 14, by1 - by0));
  for (int y = 0; y < bar.rows; ++y)
    bar.row(y).setTo(cv::Scalar(turbo_palette()[depth_level(hi - (hi - lo) * y / (bar.rows - 1.f), lo, hi)]));
  cv::rectangle(big, cv::Rect(bx - 1, by0 - 1, 16, bar.rows + 2), cv::Scalar(255, 255, 255), 1);
  char txt[64];
  // Enough decimals that the five ticks differ (a near-flat depth map spans millimetres).
  const double step = (hi - lo) / 4.0;
  const int decimals = step > 0 ? std::clamp(int(std::ceil(-std::log10(step))), 1, 3) : 1;
  for (int k = 0; k <= 4; ++k) {
    const float d = hi - (hi - lo) * k / 4.f;
    const int y = by0 + (bar.rows - 1) * k / 4;
    std::snprintf(txt, sizeof txt, "%.*f", decimals, d);
    int base = 0;
    const cv::Size sz = cv::getTextSize(txt, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
    label(big, txt, {bx - sz.width - 4, y + 4}, 0.4, cv::Scalar(255, 255, 255));
  }
  std::snprintf(txt, sizeof txt, "depth %.2f-%.2f m", lo, hi);
  caption(big, txt);
}

// rgb_big: the RGB tile before anything is drawn on it.
void label_tile(const PanelInput& in, const cv::Mat& rgb_big, cv::Mat out) {
  if (!in.labels) return blank_tile(out, "no labels (task seg not run)");
  class_colours_2x(in.labels, in.width, in.height, out);
  cv::addWeighted(rgb_big, 0.45, out, 0.55, 0, out);
  caption(out, "labels");
  // Legend: the classes present, largest first (at most 8).
  std::array<long long, 256> count{};
  for (int64_t i = 0; i < int64_t(in.width) * in.height; ++i) ++count[in.labels[i]];
  std::vector<int> present;
  for (int k = 0; k < 256; ++k)
    if (count[k] > 0) present.push_back(k);
  std::stable_sort(present.begin(), present.end(), [&](int a, int b) { return count[a] > count[b]; });
  if (present.size() > 8) present.resize(8);
  int y = out.rows - 10 - 16 * static_cast<int>(present.size() - 1);
  for (int k : present) {
    std::string name = in.seg_class_names && size_t(k) < in.seg_class_names->size() ? (*in.seg_class_names)[k]
                                                                                    : "class " + std::to_string(k);
    name = name.substr(0, name.find(','));  // ADE names: "floor, flooring" -> "floor"
    const cv::Vec3b c = class_palette()[k];
    cv::rectangle(out, cv::Rect(6, y - 10, 12, 12), cv::Scalar(c[0], c[1], c[2]), -1);
    cv::rectangle(out, cv::Rect(6, y - 10, 12, 12), cv::Scalar(0, 0, 0), 1);
    char pct[16];
    std::snprintf(pct, sizeof pct, " %.0f%%", 100.0 * count[k] / (double(in.width) * in.height));
    label(out, name + pct, {22, y}, 0.42, cv::Scalar(255, 255, 255));
    y += 16;
  }
}

// Upright frame of docs/model.md §8.2: camera at the origin looking along +y, z up.
void bev_tile(const PanelInput& in, cv::Mat t) {
  const int W = t.cols, H = t.rows;
  t.setTo(cv::Scalar(24, 24, 24));
  // Range: the frame's farthest depth (whole metres, 2 m at least), so the room fills the tile.
  double range = 2;
  if (in.depth)
    for (int64_t i = 0; i < int64_t(in.width) * in.height; ++i)
      if (std::isfinite(in.depth[i]) && in.depth[i] <= in.max_depth) range = std::max(range, double(in.depth[i]));
  range = std::min(std::ceil(range), double(in.max_depth));
  const double ppm = (H - 20) / range;  // pixels per metre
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
  for (int r = 1; r <= int(range); ++r) {
    cv::circle(t, to_px(0, 0), int(r * ppm), cv::Scalar(70, 70, 70), 1, cv::LINE_AA);
  }
  // Camera field of view.
  const double half = std::atan2(in.width / 2.0, in.fx);
  cv::line(t, to_px(0, 0), to_px(range * std::sin(half), range * std::cos(half)), cv::Scalar(120, 120, 120), 1,
           cv::LINE_AA);
  cv::line(t, to_px(0, 0), to_px(-range * std::sin(half), range * std::cos(half)), cv::Scalar(120, 120, 120), 1,
           cv::LINE_AA);
  // Boxes first (footprint: the 4 corners of one end of the vertical axis), points over them.
  for (size_t bi : best(in.boxes, in.min_score, in.max_boxes)) {
    const Box3D& b = (*in.boxes)[bi];
    const auto w = box_corners(b);
    std::vector<cv::Point> poly;
    for (int k : {0, 1, 3, 2}) {  // corners (-,-), (+,-), (+,+), (-,+) of box axes 0 and 1
      double ux, uy, uz;
      upright(w[k][0], w[k][1], w[k][2], ux, uy, uz);
      poly.push_back(to_px(ux, uy));
    }
    cv::polylines(t, poly, true, class_colour(b.label), 2, cv::LINE_AA);
  }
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
  for (int r = 1; r <= int(range); ++r)  // ring labels last, over the points
    if (r % 2 == 0 || range <= 6) {
      const cv::Point2d at = to_px(0.0, r);
      label(t, std::to_string(r) + " m", cv::Point(int(at.x) + 3, int(at.y) + 12), 0.4, cv::Scalar(220, 220, 220));
    }
  caption(t, "bird's-eye view (upright frame)");
}

}  // namespace

std::string render_panel_jpg(const PanelInput& in, int quality) {
  if (!in.rgb || in.width <= 0 || in.height <= 0) throw std::runtime_error("panel: no image");
  Canvas& c = canvas();
  const int tw = in.width * kScale, th = in.height * kScale;
  c.panel.create(2 * th, 2 * tw, CV_8UC3);
  cv::Mat tiles[4] = {c.panel(cv::Rect(0, 0, tw, th)), c.panel(cv::Rect(tw, 0, tw, th)),
                      c.panel(cv::Rect(0, th, tw, th)), c.panel(cv::Rect(tw, th, tw, th))};
  rgb_tile(in, c, tiles[0]);
  label_tile(in, tiles[0], tiles[2]);  // blends the RGB tile before boxes are drawn on it
  draw_boxes(tiles[0], in);
  draw_people(tiles[0], in);
  caption(tiles[0], in.title.empty() ? std::string("rgb") : in.title);
  depth_tile(in, tiles[1]);
  bev_tile(in, tiles[3]);
  if (in.random_weights)
    for (auto& t : tiles) stamp_random(t);
  if (!cv::imencode(".jpg", c.panel, c.jpg, {cv::IMWRITE_JPEG_QUALITY, quality}))
    throw std::runtime_error("panel: JPEG encoding failed");
  return std::string(c.jpg.begin(), c.jpg.end());
}

void write_panel_jpg(const std::string& path, const PanelInput& in, Durability durability) {
  write_file_atomic(path, render_panel_jpg(in), durability);
}

}  // namespace mmism::io
