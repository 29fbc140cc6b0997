// Semantic-segmentation head (docs/model.md §6): s = P2' + bilinear(P3', P4', P5' -> P2 size),
// two ConvBNReLU(3x3), cls 1x1 -> logits (num_classes x 48 x 64); softmax over classes (kept for
// the 3D branch's semantic fusion); labels = argmax of the bilinear upsample of the logits to the
// input size (align_corners false).
//
// Labels never materialise the num_classes x 192 x 256 upsample. Every output pixel blends the
// same four source pixels (a "quad") as its neighbours; a blend with non-negative weights lies
// between the smallest and largest of its four corner values (up to rounding), so per quad only
// the classes whose largest corner reaches the best smallest corner (less a rounding margin) can
// win. Those few candidates are evaluated with torch's arithmetic (upsample_bilinear2d CPU:
// t = x0*w0 + x1*w1 along W, then t0*h0 + t1*h1 along H) in ascending class order with a strict
// comparison, so ties keep the lower class as torch.argmax and the result equals argmax of the
// materialised upsample.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/kernels/conv2d.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

class SegHead {
 public:
  struct Work {
    Tensor s, t;  // summed pyramid, conv.0 output (64 x 48 x 64); conv.1's never leaves its tiles
    // Per thread slot: 4 rows of w2 floats (best smallest corner, magnitude, floor, largest
    // corner) and the candidate classes of a row of quads (w2 counts + w2 x classes).
    std::vector<float> rows;
    std::vector<int> cand;
    int slots = 0;
  };

  SegHead() = default;
  // h2 x w2 = P2 size; out_h x out_w = label size. num_classes is read from cls.weight; when
  // expect_classes > 0 it must match (the config's class-name count).
  SegHead(const WeightsFile& w, const std::string& prefix, int h2, int w2, int out_h, int out_w,
          int expect_classes);

  int num_classes() const { return classes_; }
  void plan(Work& work) const;
  size_t scratch_floats() const { return scratch_; }
  double gflop() const { return flops_ * 1e-9; }

  // p[k] = P(k+2)' (64 ch). logits, prob: num_classes x h2 x w2; labels: out_h * out_w.
  void run(const std::array<ConstCHW, 4>& p, Work& work, CHW logits, CHW prob, uint8_t* labels,
           float* scratch, int threads) const;
  // Labels from logits alone (also used by run); exposed for tests.
  void labels_from_logits(ConstCHW logits, Work& work, uint8_t* labels, int threads) const;

 private:
  struct Tap {
    int i0 = 0, i1 = 0;
    float w0 = 1, w1 = 0;
  };
  int h2_ = 0, w2_ = 0, out_h_ = 0, out_w_ = 0, classes_ = 0;
  Conv2d conv0_, conv1_, cls_;
  std::vector<Tap> xtap_, ytap_;
  // Output rows (cols) whose first source row (col) is i: [ylo_[i], ylo_[i+1]).
  std::vector<int> ylo_, xlo_;
  size_t scratch_ = 0;
  double flops_ = 0;
};

}  // namespace mmism
