#include "src/eval/average_precision.h"

#include <algorithm>
#include <numeric>

#include "src/eval/box_iou.h"

namespace mmism::eval {

const std::vector<std::string>& arkitscenes_classes() {
  static const std::vector<std::string> names = {
      "cabinet", "refrigerator", "shelf", "stove", "bed", "sink", "washer", "toilet", "bathtub",
      "oven", "dishwasher", "fireplace", "stool", "chair", "table", "tv_monitor", "sofa"};
  return names;
}

double voc_ap(const std::vector<double>& rec, const std::vector<double>& prec) {
  std::vector<double> mrec(rec.size() + 2), mpre(prec.size() + 2);
  mrec.front() = 0;
  mrec.back() = 1;
  mpre.front() = 0;
  mpre.back() = 0;
  std::copy(rec.begin(), rec.end(), mrec.begin() + 1);
  std::copy(prec.begin(), prec.end(), mpre.begin() + 1);
  for (size_t i = mpre.size() - 1; i > 0; --i) mpre[i - 1] = std::max(mpre[i - 1], mpre[i]);
  double ap = 0;
  for (size_t i = 0; i + 1 < mrec.size(); ++i)
    if (mrec[i + 1] != mrec[i]) ap += (mrec[i + 1] - mrec[i]) * mpre[i + 1];
  return ap;
}

ApResult average_precision(std::vector<ScoredBox> dets,
                           const std::map<std::string, std::vector<io::GtBox>>& gt_by_image,
                           double iou_threshold) {
  ApResult r;
  std::map<std::string, std::vector<bool>> matched;
  for (const auto& [img, boxes] : gt_by_image) {
    r.npos += static_cast<int>(boxes.size());
    matched[img].assign(boxes.size(), false);
  }
  std::stable_sort(dets.begin(), dets.end(),
                   [](const ScoredBox& a, const ScoredBox& b) { return a.score > b.score; });
  r.ndet = static_cast<int>(dets.size());
  std::vector<double> rec, prec;
  int tp = 0, fp = 0;
  for (const auto& d : dets) {
    bool is_tp = false;
    const auto it = gt_by_image.find(d.image_id);
    if (it != gt_by_image.end() && !it->second.empty()) {
      double best = -1;
      size_t jbest = 0;
      for (size_t j = 0; j < it->second.size(); ++j) {
        const double iou = box_iou_3d(d.box, it->second[j]);
        if (iou > best) {
          best = iou;
          jbest = j;
        }
      }
      auto& m = matched[d.image_id];
      if (best > iou_threshold && !m[jbest]) {
        m[jbest] = true;
        is_tp = true;
      }
    }
    is_tp ? ++tp : ++fp;
    rec.push_back(r.npos > 0 ? static_cast<double>(tp) / r.npos : 0.0);
    prec.push_back(static_cast<double>(tp) / (tp + fp));
  }
  r.tp = tp;
  r.recall = r.npos > 0 ? static_cast<double>(tp) / r.npos : 0.0;
  r.precision = r.ndet > 0 ? static_cast<double>(tp) / r.ndet : 0.0;
  r.ap = r.npos > 0 ? voc_ap(rec, prec) : 0.0;
  return r;
}

DetectionResult evaluate_detections(const std::vector<ScoredBox>& dets,
                                    const std::vector<ScoredBox>& gts,
                                    const std::vector<std::string>& classes,
                                    double iou_threshold) {
  DetectionResult out;
  out.classes = classes;
  double sum = 0;
  for (const auto& cls : classes) {
    std::vector<ScoredBox> d;
    for (const auto& b : dets)
      if (b.box.label == cls) d.push_back(b);
    std::map<std::string, std::vector<io::GtBox>> g;
    for (const auto& b : gts)
      if (b.box.label == cls) g[b.image_id].push_back(b.box);
    ApResult r = average_precision(std::move(d), g, iou_threshold);
    if (r.npos > 0) {
      sum += r.ap;
      ++out.classes_with_gt;
    }
    out.per_class.push_back(r);
  }
  out.map = out.classes_with_gt > 0 ? sum / out.classes_with_gt : 0.0;
  return out;
}

}  // namespace mmism::eval
