// Label agreement with the teacher's per-pixel ADE20K-150 labels: pixel accuracy and mIoU
// (mean over classes present in the ground truth or the prediction). Ground-truth values
// >= num_classes (e.g. 255) are ignored; predicted values >= num_classes are simply wrong.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mmism::eval {

class LabelAccumulator {
 public:
  explicit LabelAccumulator(int num_classes = 150);
  void add(const uint8_t* pred, const uint8_t* gt, size_t n);
  long long pixels() const { return total_; }
  double accuracy() const;  // 0 when no pixels
  double miou() const;      // 0 when no pixels

 private:
  int num_classes_;
  long long total_ = 0, correct_ = 0;
  std::vector<long long> inter_, gt_count_, pred_count_;
};

}  // namespace mmism::eval
