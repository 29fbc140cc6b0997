#include "heads/seg_head.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "kernels/elementwise.h"
#include "kernels/resize.h"
#include "weights/load_layers.h"

namespace mmism {
namespace {

Conv2d::Spec spec(int in_c, int out_c, int k, Act act) {
  Conv2d::Spec s;
  s.in_c = in_c;
  s.out_c = out_c;
  s.kh = s.kw = k;
  s.pad = k / 2;
  s.act = act;
  return s;
}

constexpr int C = 64;

}  // namespace

SegHead::SegHead(const WeightsFile& w, const std::string& prefix, int h2, int w2, int out_h,
                 int out_w, int expect_classes)
    : h2_(h2), w2_(w2), out_h_(out_h), out_w_(out_w) {
  const TensorEntry& e = w.entry(prefix + "cls.weight");
  if (e.shape.size() != 4 || e.shape[1] != C || e.shape[2] != 1 || e.shape[3] != 1 || e.shape[0] < 1)
    throw WeightsError(w.source() + ": tensor " + e.name + " has shape " + shape_str(e.shape) +
                       ", expected [num_classes, 64, 1, 1]");
  classes_ = int(e.shape[0]);
  if (classes_ > 256)
    throw WeightsError(w.source() + ": tensor " + e.name + ": " + std::to_string(classes_) +
                       " classes do not fit 8-bit labels");
  if (expect_classes > 0 && classes_ != expect_classes)
    throw WeightsError(w.source() + ": tensor " + e.name + " has " + std::to_string(classes_) +
                       " classes but the config names " + std::to_string(expect_classes));
  conv0_ = load_conv(w, prefix + "conv.0.0", prefix + "conv.0.1", spec(C, C, 3, Act::ReLU));
  conv1_ = load_conv(w, prefix + "conv.1.0", prefix + "conv.1.1", spec(C, C, 3, Act::ReLU));
  cls_ = load_conv(w, prefix + "cls", "", spec(C, classes_, 1, Act::None));
  for (const Conv2d* c : {&conv0_, &conv1_, &cls_}) {
    flops_ += c->flops(h2, w2);
    scratch_ = std::max(scratch_, c->scratch_floats(h2, w2));
  }
  // torch area_pixel_compute_source_index (align_corners false) + linear weights.
  auto taps = [](int in, int out) {
    std::vector<Tap> t(out);
    const float scale = float(in) / float(out);
    for (int d = 0; d < out; ++d) {
      float src = float(double(scale) * (d + 0.5) - 0.5);
      if (src < 0.f) src = 0.f;
      const int i0 = int(std::floor(src));
      const float l1 = std::min(std::max(src - float(i0), 0.f), 1.f);
      t[d].i0 = i0;
      t[d].i1 = i0 + (i0 < in - 1 ? 1 : 0);
      t[d].w0 = 1.f - l1;
      t[d].w1 = l1;
    }
    return t;
  };
  xtap_ = taps(w2, out_w);
  ytap_ = taps(h2, out_h);
}

void SegHead::plan(Work& work) const {
  work.s.resize({1, C, h2_, w2_});
  work.t.resize({1, C, h2_, w2_});
  work.conv1.resize({1, C, h2_, w2_});
  work.slots = int(std::min(8u, std::max(1u, std::thread::hardware_concurrency())));
  work.rows.resize({work.slots, (2 * classes_ + 2) * int64_t(out_w_)});
  for (Tensor* t : {&work.s, &work.t, &work.conv1, &work.rows}) t->fill(0.f);
}

void SegHead::labels_from_logits(ConstCHW L, Work& work, uint8_t* labels, int threads) const {
  if (L.c != classes_ || L.h != h2_ || L.w != w2_)
    throw std::invalid_argument("SegHead::labels_from_logits: logits have the wrong size");
  if (work.slots < 1 || work.rows.empty()) throw std::logic_error("SegHead: work not planned");
  const int nt = std::max(1, std::min(threads, work.slots));
  const int OW = out_w_, OH = out_h_, NC = classes_;
  const int64_t slot_floats = (2 * int64_t(NC) + 2) * OW;
  auto rows_of_thread = [&](int tid, int team) {
    float* slot = work.rows.data() + tid * slot_floats;
    float* rowbuf[2] = {slot, slot + int64_t(NC) * OW};
    int rowsrc[2] = {-1, -1};
    float* best = slot + 2 * int64_t(NC) * OW;
    float* arg = best + OW;
    const int y_lo = int(int64_t(OH) * tid / team), y_hi = int(int64_t(OH) * (tid + 1) / team);
    // Horizontally interpolated source row r for every class, into buffer b.
    auto make_row = [&](int b, int r) {
      float* dst = rowbuf[b];
      for (int c = 0; c < NC; ++c) {
        const float* src = L.channel(c) + int64_t(r) * L.w;
        float* d = dst + int64_t(c) * OW;
        for (int x = 0; x < OW; ++x) {
          const Tap& t = xtap_[x];
          d[x] = src[t.i0] * t.w0 + src[t.i1] * t.w1;
        }
      }
      rowsrc[b] = r;
    };
    auto row_for = [&](int r, int avoid) -> const float* {
      for (int b = 0; b < 2; ++b)
        if (rowsrc[b] == r) return rowbuf[b];
      const int b = (avoid >= 0 && rowsrc[0] == avoid) ? 1 : 0;
      make_row(b, r);
      return rowbuf[b];
    };
    for (int y = y_lo; y < y_hi; ++y) {
      const Tap& ty = ytap_[y];
      const float* r0 = row_for(ty.i0, -1);
      const float* r1 = row_for(ty.i1, ty.i0);
      const float h0 = ty.w0, h1 = ty.w1;
      for (int x = 0; x < OW; ++x) {
        best[x] = r0[x] * h0 + r1[x] * h1;
        arg[x] = 0.f;
      }
      for (int c = 1; c < NC; ++c) {
        const float* a = r0 + int64_t(c) * OW;
        const float* b = r1 + int64_t(c) * OW;
        const float cf = float(c);
        for (int x = 0; x < OW; ++x) {
          const float v = a[x] * h0 + b[x] * h1;
          const bool gt = v > best[x];  // strict: ties keep the lower class
          best[x] = gt ? v : best[x];
          arg[x] = gt ? cf : arg[x];
        }
      }
      uint8_t* lrow = labels + int64_t(y) * OW;
      for (int x = 0; x < OW; ++x) lrow[x] = uint8_t(arg[x]);
    }
  };
  // No OpenMP region with one thread (libgomp would allocate a team for it).
  if (nt > 1) {
#pragma omp parallel num_threads(nt)
    {
#ifdef _OPENMP
      rows_of_thread(omp_get_thread_num(), omp_get_num_threads());
#else
      rows_of_thread(0, 1);
#endif
    }
  } else {
    rows_of_thread(0, 1);
  }
}

void SegHead::run(const std::array<ConstCHW, 4>& p, Work& work, CHW logits, CHW prob,
                  uint8_t* labels, float* scratch, int threads) const {
  for (int l = 0; l < 4; ++l)
    if (p[l].c != C || p[l].h != (h2_ >> l) || p[l].w != (w2_ >> l))
      throw std::invalid_argument("SegHead::run: P" + std::to_string(l + 2) + " has the wrong size");
  if (logits.c != classes_ || logits.h != h2_ || logits.w != w2_ || prob.c != classes_ ||
      prob.h != h2_ || prob.w != w2_)
    throw std::invalid_argument("SegHead::run: logits / prob have the wrong size");
  if (work.s.numel() < int64_t(C) * h2_ * w2_) throw std::logic_error("SegHead: work not planned");
  CHW s{work.s.data(), C, h2_, w2_};
  std::memcpy(s.data, p[0].data, sizeof(float) * size_t(s.numel()));
  for (int l = 1; l < 4; ++l) add_resize_bilinear(p[l], s, threads);
  CHW t{work.t.data(), C, h2_, w2_};
  conv0_.run(s, t, scratch, threads);
  CHW u{work.conv1.data(), C, h2_, w2_};
  conv1_.run(t, u, scratch, threads);
  cls_.run(u, logits, scratch, threads);
  softmax_channels(logits, prob, threads);
  if (labels) labels_from_logits(logits, work, labels, threads);
}

}  // namespace mmism
