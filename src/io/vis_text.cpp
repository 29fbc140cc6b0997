// The glyph-outline cache of vis_text.h.
//
// cv::putText draws glyph i of a string at pen + K_i * hscale / 65536 px (OpenCV's 16-bit
// fixed point), K_i the advance of the text before it in font units and hscale =
// round(scale * 65536); its raster depends only on that position's fraction, (K_i * hscale)
// mod 65536. A glyph's outline is therefore cached per (scale, character, fraction), and made
// by letting cv::putText draw the same prefix followed by 4096 spaces (65536 font units, which
// change no fraction) and the glyph: the prefix lands far off the canvas and the glyph on it,
// at exactly the string's sub-pixel position.
#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "src/io/vis_text.h"

namespace mmism::io {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kOutline = 3;              // the black stroke's thickness
constexpr int64_t kFixedOne = 1 << 16;   // putText's XY_ONE
constexpr int kSpacesPerTurn = 4096;     // x 16 font units (a space) = one whole turn of fraction
constexpr size_t kMaxGlyphs = 1 << 14;   // the cache starts again beyond this many

bool printable(unsigned char c) { return c >= 32 && c < 127; }

// Advance of each printable ASCII glyph in font units: getTextSize at scale 1 and thickness 0
// sums exactly these integers.
const std::array<int, 95>& advances() {
  static const std::array<int, 95> a = [] {
    std::array<int, 95> out{};
    for (int c = 32; c < 127; ++c) {
      int base = 0;
      out[c - 32] = cv::getTextSize(std::string(1, char(c)), kFont, 1.0, 0, &base).width;
    }
    return out;
  }();
  return a;
}

// What the outline leaves of the pixels below it (255 = untouched, 0 = black), cropped to
// where it draws; `offset` is the crop's top-left relative to the glyph's whole-pixel pen.
struct Glyph {
  cv::Mat1b keep;
  cv::Point offset;
};

using GlyphCache = std::unordered_map<uint64_t, Glyph>;

GlyphCache& glyph_cache() {
  thread_local GlyphCache cache;
  return cache;
}

// The outline of text[i] in `text` at `scale`; k = the advance of text[0, i) in font units.
const Glyph& outline_glyph(const std::string& text, size_t i, int64_t k, double scale, int hscale) {
  const unsigned char c = text[i];
  const int64_t fraction = (k * hscale) & (kFixedOne - 1);
  const uint64_t key = (uint64_t(hscale) << 24) | (uint64_t(c) << 16) | uint64_t(fraction);
  GlyphCache& cache = glyph_cache();
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  if (cache.size() >= kMaxGlyphs) cache.clear();
  // Hershey glyphs stay within +-32 font units of the baseline and inside their advance.
  const int pad = kOutline + 2, reach = int(std::ceil(32 * scale)) + pad;
  cv::Mat1b canvas(2 * reach, int(std::ceil(advances()[c - 32] * scale)) + 2 * pad, uchar(255));
  const int64_t shifted = (k + int64_t(kSpacesPerTurn) * advances()[0]) * hscale;  // its pen, fixed point
  const cv::Point org(pad - int(shifted >> 16), reach);
  cv::putText(canvas, text.substr(0, i) + std::string(kSpacesPerTurn, ' ') + char(c), org, kFont, scale,
              cv::Scalar(0), kOutline, cv::LINE_AA);
  const cv::Rect drawn = cv::boundingRect(uchar(255) - canvas);
  Glyph g;
  if (!drawn.empty()) g.keep = canvas(drawn).clone();
  g.offset = drawn.tl() - cv::Point(pad, reach);
  return cache.emplace(key, std::move(g)).first->second;
}

// img *= keep / 255 under the glyph, clipped to the image.
void darken(cv::Mat& img, const Glyph& g, cv::Point pen) {
  const cv::Rect at(pen + g.offset, g.keep.size());
  const cv::Rect clipped = at & cv::Rect(0, 0, img.cols, img.rows);
  for (int y = clipped.y; y < clipped.br().y; ++y) {
    uchar* p = img.ptr<uchar>(y) + 3 * clipped.x;
    const uchar* keep = g.keep.ptr<uchar>(y - at.y) + (clipped.x - at.x);
    for (int x = 0; x < 3 * clipped.width; ++x) p[x] = uchar((p[x] * keep[x / 3] + 127) / 255);
  }
}

}  // namespace

void put_outlined_text(cv::Mat& img, const std::string& text, cv::Point org, double scale,
                       const cv::Scalar& colour) {
  bool ascii = img.type() == CV_8UC3;
  for (unsigned char c : text) ascii = ascii && printable(c);
  if (!ascii) {
    cv::putText(img, text, org, kFont, scale, cv::Scalar(0, 0, 0), kOutline, cv::LINE_AA);
  } else {
    const int hscale = cvRound(scale * double(kFixedOne));  // as putText computes it
    int64_t k = 0;
    for (size_t i = 0; i < text.size(); ++i) {
      if (text[i] != ' ') {
        const cv::Point pen(org.x + int((k * hscale) >> 16), org.y);
        darken(img, outline_glyph(text, i, k, scale, hscale), pen);
      }
      k += advances()[(unsigned char)text[i] - 32];
    }
  }
  cv::putText(img, text, org, kFont, scale, colour, 1, cv::LINE_AA);
}

}  // namespace mmism::io
