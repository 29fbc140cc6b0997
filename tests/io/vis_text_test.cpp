// put_outlined_text (src/io/vis_text.h) against its oracle, the two cv::putText calls it stands
// for, on the panel's strings and scales: the cached glyph outlines must sit at putText's exact
// sub-pixel positions (a glyph off by a fraction of a pixel differs by tens of levels).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <string>
#include <vector>

#include "src/io/vis_text.h"

using mmism::io::put_outlined_text;

namespace {

// putText blends every overlapping segment of the 3-px stroke into the image and rounds each
// time (up to half a level each; a glyph's joints overlap a dozen segments), the cache rounds
// once: a few levels apart at the anti-aliased edge, never more than this.
constexpr double kMaxLevels = 8;

cv::Mat oracle(const cv::Mat& bg, const std::string& text, cv::Point org, double scale, const cv::Scalar& colour) {
  cv::Mat m = bg.clone();
  cv::putText(m, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(m, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
  return m;
}

cv::Mat drawn(const cv::Mat& bg, const std::string& text, cv::Point org, double scale, const cv::Scalar& colour) {
  cv::Mat m = bg.clone();
  put_outlined_text(m, text, org, scale, colour);
  return m;
}

std::vector<cv::Mat> backgrounds() {
  cv::Mat noise(120, 400, CV_8UC3);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, {9, 9}, 3);
  return {noise, cv::Mat(120, 400, CV_8UC3, cv::Scalar(255, 255, 255)), cv::Mat(120, 400, CV_8UC3, cv::Scalar(30, 90, 200))};
}

const std::vector<std::string> kTexts = {"chair 0.87", "41000001_305.244 (ground truth)", "depth 0.70-4.28 m",
                                         "bird's-eye view (upright frame)", "floor 32%", "10 m", "2.150",
                                         "{[WMQ@#&~]} jgpqy |!;"};
const double kScales[] = {0.4, 0.42, 0.45, 0.5, 0.7};

}  // namespace

TEST(OutlinedText, MatchesPutTextAtEveryScale) {
  for (const cv::Mat& bg : backgrounds())
    for (double scale : kScales)
      for (const std::string& t : kTexts) {
        const cv::Point org(7, 60);
        const cv::Scalar colour(0, 255, 255);
        const cv::Mat want = oracle(bg, t, org, scale, colour);
        const cv::Mat got = drawn(bg, t, org, scale, colour);
        EXPECT_LE(cv::norm(got, want, cv::NORM_INF), kMaxLevels) << "'" << t << "' at scale " << scale;
        EXPECT_GT(cv::norm(got, bg, cv::NORM_INF), 100) << "'" << t << "' drew nothing";
      }
}

TEST(OutlinedText, CachedGlyphsDrawTheSame) {
  const cv::Mat bg = backgrounds()[0];
  const cv::Mat first = drawn(bg, "table 0.61", {20, 50}, 0.45, cv::Scalar(255, 0, 255));
  EXPECT_EQ(cv::norm(drawn(bg, "table 0.61", {20, 50}, 0.45, cv::Scalar(255, 0, 255)), first, cv::NORM_INF), 0);
  // The same glyphs elsewhere in another string: at their own positions, still putText's.
  const std::string t = "0.61 table 0.61";
  EXPECT_LE(cv::norm(drawn(bg, t, {31, 70}, 0.45, cv::Scalar(255, 0, 255)),
                     oracle(bg, t, {31, 70}, 0.45, cv::Scalar(255, 0, 255)), cv::NORM_INF),
            kMaxLevels);
}

// Clipped text: cv::putText folds the anti-aliased coverage that falls outside the image onto
// its outermost row and column, the cache crops it; the rest of the image matches.
TEST(OutlinedText, ClippedAtTheImageBorder) {
  const cv::Mat bg = backgrounds()[0];
  const cv::Rect inside(1, 1, bg.cols - 2, bg.rows - 2);
  for (cv::Point org : {cv::Point(-25, 8), cv::Point(340, 118), cv::Point(380, 60), cv::Point(-500, -500)}) {
    const std::string t = "sofa 0.93";
    const cv::Mat got = drawn(bg, t, org, 0.5, cv::Scalar(255, 255, 255));
    const cv::Mat want = oracle(bg, t, org, 0.5, cv::Scalar(255, 255, 255));
    EXPECT_LE(cv::norm(got(inside), want(inside), cv::NORM_INF), kMaxLevels) << org;
  }
}

TEST(OutlinedText, NonAsciiIsPutTextItself) {
  const cv::Mat bg = backgrounds()[0];
  const std::string t = "caf\xc3\xa9 0.5";
  EXPECT_EQ(cv::norm(drawn(bg, t, {10, 50}, 0.45, cv::Scalar(0, 255, 0)),
                     oracle(bg, t, {10, 50}, 0.45, cv::Scalar(0, 255, 0)), cv::NORM_INF),
            0);
}
