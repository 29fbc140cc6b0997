#include "src/eval/label_metrics.h"

namespace mmism::eval {

LabelAccumulator::LabelAccumulator(int num_classes)
    : num_classes_(num_classes), inter_(num_classes, 0), gt_count_(num_classes, 0),
      pred_count_(num_classes, 0) {}

void LabelAccumulator::add(const uint8_t* pred, const uint8_t* gt, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const int g = gt[i], p = pred[i];
    if (g >= num_classes_) continue;
    ++total_;
    ++gt_count_[g];
    if (p < num_classes_) ++pred_count_[p];
    if (p == g) {
      ++correct_;
      ++inter_[g];
    }
  }
}

double LabelAccumulator::accuracy() const {
  return total_ > 0 ? static_cast<double>(correct_) / total_ : 0.0;
}

double LabelAccumulator::miou() const {
  double sum = 0;
  int classes = 0;
  for (int c = 0; c < num_classes_; ++c) {
    const long long uni = gt_count_[c] + pred_count_[c] - inter_[c];
    if (uni <= 0) continue;
    sum += static_cast<double>(inter_[c]) / uni;
    ++classes;
  }
  return classes > 0 ? sum / classes : 0.0;
}

}  // namespace mmism::eval
