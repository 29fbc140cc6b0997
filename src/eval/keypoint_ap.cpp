#include "src/eval/keypoint_ap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

namespace mmism::eval {
namespace {

constexpr double kSigmas[17] = {.026, .025, .025, .035, .035, .079, .079, .072, .072,
                                .062, .062, .107, .107, .087, .087, .089, .089};
constexpr double kEps = std::numeric_limits<double>::epsilon();  // np.spacing(1)
constexpr int kThresholds = 10, kRecallSamples = 101;

// numpy.linspace values: start + i * step, the last exactly `stop`.
double linspace(double start, double stop, int n, int i) {
  return i == n - 1 ? stop : start + i * ((stop - start) / (n - 1));
}

struct ImageResult {
  std::vector<double> scores;                         // kept detections, best first
  std::vector<std::array<bool, kThresholds>> matched, ignored;
  int gts = 0;                                        // non-ignored
};

ImageResult evaluate_image(std::vector<const KeypointGt*> g, std::vector<const KeypointDet*> d,
                           int max_dets) {
  std::stable_sort(g.begin(), g.end(), [](auto* a, auto* b) { return !a->ignore && b->ignore; });
  std::stable_sort(d.begin(), d.end(), [](auto* a, auto* b) { return a->score > b->score; });
  if (static_cast<int>(d.size()) > max_dets) d.resize(max_dets);
  ImageResult r;
  for (auto* x : g) r.gts += !x->ignore;
  std::vector<std::vector<double>> ious(d.size(), std::vector<double>(g.size()));
  for (size_t i = 0; i < d.size(); ++i)
    for (size_t j = 0; j < g.size(); ++j) ious[i][j] = oks(*g[j], *d[i]);
  r.matched.assign(d.size(), {});
  r.ignored.assign(d.size(), {});
  for (auto* x : d) r.scores.push_back(x->score);
  for (int t = 0; t < kThresholds; ++t) {
    const double thr = linspace(0.5, 0.95, kThresholds, t);
    std::vector<bool> gt_taken(g.size(), false);
    for (size_t i = 0; i < d.size(); ++i) {
      double best = std::min(thr, 1 - 1e-10);
      int m = -1;
      for (size_t j = 0; j < g.size(); ++j) {
        if (gt_taken[j] && !g[j]->crowd) continue;
        if (m > -1 && !g[m]->ignore && g[j]->ignore) break;  // non-ignored match found
        if (ious[i][j] < best) continue;
        best = ious[i][j];
        m = static_cast<int>(j);
      }
      if (m == -1) continue;
      r.ignored[i][t] = g[m]->ignore;
      r.matched[i][t] = true;
      gt_taken[m] = true;
    }
  }
  return r;
}

}  // namespace

double oks(const KeypointGt& g, const KeypointDet& d) {
  int labelled = 0;
  for (int k = 0; k < 17; ++k) labelled += g.kp[3 * k + 2] > 0;
  const double x0 = g.bbox[0] - g.bbox[2], x1 = g.bbox[0] + 2 * g.bbox[2];
  const double y0 = g.bbox[1] - g.bbox[3], y1 = g.bbox[1] + 2 * g.bbox[3];
  double sum = 0;
  for (int k = 0; k < 17; ++k) {
    const double xd = d.kp[3 * k], yd = d.kp[3 * k + 1];
    double dx, dy;
    if (labelled > 0) {
      if (!(g.kp[3 * k + 2] > 0)) continue;
      dx = xd - g.kp[3 * k];
      dy = yd - g.kp[3 * k + 1];
    } else {
      dx = std::max(0.0, x0 - xd) + std::max(0.0, xd - x1);
      dy = std::max(0.0, y0 - yd) + std::max(0.0, yd - y1);
    }
    const double var = (2 * kSigmas[k]) * (2 * kSigmas[k]);
    sum += std::exp(-((dx * dx + dy * dy) / var / (g.area + kEps) / 2));
  }
  return sum / (labelled > 0 ? labelled : 17);
}

KeypointApResult evaluate_keypoints(const std::vector<KeypointGt>& gts,
                                    const std::vector<KeypointDet>& dets, int max_dets) {
  std::map<std::string, std::pair<std::vector<const KeypointGt*>, std::vector<const KeypointDet*>>> by_image;
  for (const auto& g : gts) by_image[g.image].first.push_back(&g);
  for (const auto& d : dets) by_image[d.image].second.push_back(&d);
  KeypointApResult res;
  struct Row {
    double score;
    std::array<bool, kThresholds> matched, ignored;
  };
  std::vector<Row> rows;
  for (const auto& [image, gd] : by_image) {
    const ImageResult r = evaluate_image(gd.first, gd.second, max_dets);
    ++res.images;
    res.gts += r.gts;
    for (size_t i = 0; i < r.scores.size(); ++i) rows.push_back({r.scores[i], r.matched[i], r.ignored[i]});
  }
  res.dets = static_cast<int>(rows.size());
  res.has_gt = res.gts > 0;
  if (!res.has_gt) return res;
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.score > b.score; });
  double total = 0;
  for (int t = 0; t < kThresholds; ++t) {
    std::vector<double> rc, pr;
    double tp = 0, fp = 0;
    for (const Row& row : rows) {
      if (row.ignored[t]) continue;  // neither a TP nor an FP, but still a point of the curve
      (row.matched[t] ? tp : fp) += 1;
      rc.push_back(tp / res.gts);
      pr.push_back(tp / (tp + fp + kEps));
    }
    // COCOeval keeps ignored detections as points with unchanged tp/fp; they never change the
    // sampled precision (equal to their neighbour's), so leaving them out is the same.
    for (size_t i = pr.size(); i-- > 1;) pr[i - 1] = std::max(pr[i - 1], pr[i]);
    double sum = 0;
    for (int k = 0; k < kRecallSamples; ++k) {
      const double r = linspace(0.0, 1.0, kRecallSamples, k);
      const auto it = std::lower_bound(rc.begin(), rc.end(), r);
      if (it != rc.end()) sum += pr[static_cast<size_t>(it - rc.begin())];
    }
    res.ap_at[t] = sum / kRecallSamples;
    res.recall_at[t] = rc.empty() ? 0 : rc.back();
    total += res.ap_at[t];
  }
  res.ap = total / kThresholds;
  res.ap50 = res.ap_at[0];
  res.ap75 = res.ap_at[5];
  return res;
}

}  // namespace mmism::eval
