#include "heads/seg_head.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "src/kernels/elementwise.h"
#include "src/kernels/resize.h"
#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {


constexpr int C = 64;

// Quads of one row pair (source rows A, B; columns j, j+1, the last column paired with itself):
// running best smallest corner and largest magnitude. Split so both loops vectorise.
void quad_lo(const float* __restrict A, const float* __restrict B, int n, float* __restrict best_lo,
             float* __restrict mag) {
  for (int j = 0; j + 1 < n; ++j) {
    const float lo = std::min(std::min(A[j], A[j + 1]), std::min(B[j], B[j + 1]));
    const float hi = std::max(std::max(A[j], A[j + 1]), std::max(B[j], B[j + 1]));
    best_lo[j] = std::max(best_lo[j], lo);
    mag[j] = std::max(mag[j], std::max(std::fabs(lo), std::fabs(hi)));
  }
  const int j = n - 1;
  const float lo = std::min(A[j], B[j]), hi = std::max(A[j], B[j]);
  best_lo[j] = std::max(best_lo[j], lo);
  mag[j] = std::max(mag[j], std::max(std::fabs(lo), std::fabs(hi)));
}
// Largest corner of each quad of the row pair.
void quad_hi(const float* __restrict A, const float* __restrict B, int n, float* __restrict hi) {
  for (int j = 0; j + 1 < n; ++j) hi[j] = std::max(std::max(A[j], A[j + 1]), std::max(B[j], B[j + 1]));
  hi[n - 1] = std::max(A[n - 1], B[n - 1]);
}

// Whether any hi[j] reaches floor[j] (NaN counts as reaching); a vectorisable OR reduction.
bool any_reaches(const float* __restrict hi, const float* __restrict floor_v, int n) {
  int any = 0;
  for (int j = 0; j < n; ++j) any |= !(hi[j] < floor_v[j]);
  return any != 0;
}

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
  conv0_ = load_conv(w, prefix + "conv.0.0", Bias::No, prefix + "conv.0.1", conv_spec(C, C, 3, Act::ReLU));
  conv1_ = load_conv(w, prefix + "conv.1.0", Bias::No, prefix + "conv.1.1", conv_spec(C, C, 3, Act::ReLU));
  cls_ = load_conv(w, prefix + "cls", Bias::Yes, "", conv_spec(C, classes_, 1, Act::None));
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
  // Source indices are non-decreasing in the output index: group outputs by their first tap.
  auto ranges = [](const std::vector<Tap>& t, int in) {
    std::vector<int> lo(in + 1, int(t.size()));
    for (int d = int(t.size()) - 1; d >= 0; --d) lo[t[d].i0] = d;
    for (int i = in - 1; i >= 0; --i) lo[i] = std::min(lo[i], lo[i + 1]);
    return lo;
  };
  ylo_ = ranges(ytap_, h2);
  xlo_ = ranges(xtap_, w2);
  // labels_from_logits pairs source column j with min(j + 1, w2 - 1) (true when upsampling).
  for (const Tap& t : xtap_)
    if (t.i1 != std::min(t.i0 + 1, w2 - 1)) throw std::invalid_argument("SegHead: labels must upsample");
  for (const Tap& t : ytap_)
    if (t.i1 != std::min(t.i0 + 1, h2 - 1)) throw std::invalid_argument("SegHead: labels must upsample");
}

void SegHead::plan(Work& work) const {
  work.s.resize({1, C, h2_, w2_});
  work.t.resize({1, C, h2_, w2_});
  work.slots = int(std::min(16u, std::max(1u, std::thread::hardware_concurrency())));
  work.rows.assign(size_t(work.slots) * 4 * w2_, 0.f);
  work.cand.assign(size_t(work.slots) * w2_ * (classes_ + 1), 0);
  for (Tensor* t : {&work.s, &work.t}) t->fill(0.f);
}

void SegHead::labels_from_logits(ConstCHW L, Work& work, uint8_t* labels, int threads) const {
  if (L.c != classes_ || L.h != h2_ || L.w != w2_)
    throw std::invalid_argument("SegHead::labels_from_logits: logits have the wrong size");
  if (work.slots < 1 || work.cand.size() != size_t(work.slots) * w2_ * (classes_ + 1))
    throw std::logic_error("SegHead: work not planned");
  const int nt = std::max(1, std::min(threads, work.slots));
  const int NC = classes_, OW = out_w_, W2 = w2_;

  // All output pixels whose first source row lies in [r0, r1); quads (i0, j) pair source rows
  // i0, i1 and columns j, min(j + 1, W2 - 1).
  auto label_rows = [&](int slot, int r0, int r1) {
    float* best_lo = work.rows.data() + size_t(slot) * 4 * W2;
    float* mag = best_lo + W2;
    float* floor_v = mag + W2;
    float* hi = floor_v + W2;
    int* count = work.cand.data() + size_t(slot) * W2 * (NC + 1);
    int* cand = count + W2;  // W2 x NC
    for (int i0 = r0; i0 < r1; ++i0) {
      const int y0 = ylo_[i0], y1 = ylo_[i0 + 1];
      if (y0 == y1) continue;
      const int i1 = ytap_[y0].i1;
      // Pass 1, vectorised over the quads of the row: best smallest corner and magnitude.
      for (int j = 0; j < W2; ++j) {
        best_lo[j] = -INFINITY;
        mag[j] = 0.f;
      }
      for (int c = 0; c < NC; ++c) {
        const float* A = L.channel(c) + int64_t(i0) * W2;
        const float* B = L.channel(c) + int64_t(i1) * W2;
        quad_lo(A, B, W2, best_lo, mag);
      }
      // A blend of four values rounds by a few ulp of their magnitude; 1e-5 relative is ample.
      for (int j = 0; j < W2; ++j) {
        floor_v[j] = best_lo[j] - (1e-5f * mag[j] + 1e-30f);
        count[j] = 0;
      }
      // Pass 2: the classes whose largest corner reaches the floor, in ascending order.
      for (int c = 0; c < NC; ++c) {
        const float* A = L.channel(c) + int64_t(i0) * W2;
        const float* B = L.channel(c) + int64_t(i1) * W2;
        quad_hi(A, B, W2, hi);
        if (!any_reaches(hi, floor_v, W2)) continue;  // most classes, most rows
        for (int j = 0; j < W2; ++j)
          if (!(hi[j] < floor_v[j])) cand[j * NC + count[j]++] = c;  // NaN stays a candidate
      }
      // Exact blends of the candidates for every output pixel of the row of quads.
      for (int j0 = 0; j0 < W2; ++j0) {
        const int x0 = xlo_[j0], x1 = xlo_[j0 + 1];
        if (x0 == x1) continue;
        const int j1 = xtap_[x0].i1, n = count[j0];
        const int* cj = cand + j0 * NC;
        const int64_t o00 = int64_t(i0) * W2 + j0, o01 = int64_t(i0) * W2 + j1;
        const int64_t o10 = int64_t(i1) * W2 + j0, o11 = int64_t(i1) * W2 + j1;
        for (int y = y0; y < y1; ++y) {
          const float h0 = ytap_[y].w0, h1 = ytap_[y].w1;
          uint8_t* lrow = labels + int64_t(y) * OW;
          for (int x = x0; x < x1; ++x) {
            const float w0 = xtap_[x].w0, w1 = xtap_[x].w1;
            float best = 0.f;
            int arg = 0;
            for (int k = 0; k < n; ++k) {
              const float* Lc = L.channel(cj[k]);
              const float t0 = Lc[o00] * w0 + Lc[o01] * w1;
              const float t1 = Lc[o10] * w0 + Lc[o11] * w1;
              const float v = t0 * h0 + t1 * h1;
              if (k == 0 || v > best) {  // strict: ties keep the lower class
                best = v;
                arg = cj[k];
              }
            }
            lrow[x] = uint8_t(arg);
          }
        }
      }
    }
  };
  // No OpenMP region with one thread (libgomp would allocate a team for it).
  kern::parallel(nt, [&](int tid, int team) {
    label_rows(tid, int(int64_t(h2_) * tid / team), int(int64_t(h2_) * (tid + 1) / team));
  });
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
  // s = P2' + up(P3') + up(P4') + up(P5'), kSumChannels channels at a time: the block stays in
  // L2 over the four terms, the resize computes its taps once per block rather than per
  // channel, and the whole sum is one parallel region (the per-element order of the additions
  // is unchanged).
  constexpr int kSumChannels = 8;
  auto sum_block = [&](int c0) {
    const int n = std::min(kSumChannels, C - c0);
    CHW sb{s.channel(c0), n, h2_, w2_};
    std::memcpy(sb.data, p[0].channel(c0), sizeof(float) * size_t(sb.numel()));
    for (int l = 1; l < 4; ++l) add_resize_bilinear(ConstCHW(p[l].channel(c0), n, p[l].h, p[l].w), sb, 1);
  };
  const int blocks = (C + kSumChannels - 1) / kSumChannels;
  kern::parallel_for(threads, blocks, [&](int64_t b) { sum_block(int(b) * kSumChannels); });
  CHW t{work.t.data(), C, h2_, w2_};
  conv0_.run(s, t, scratch, threads);
  // conv.1 and cls as one pass: each pixel tile of conv.1 goes through cls while it is in L1,
  // so conv.1's map is never stored (bit for bit the two convs one after the other).
  conv1_.run_pointwise_tails(t, C, &cls_, &logits, scratch, threads);
  softmax_channels(logits, prob, threads);
  if (labels) labels_from_logits(logits, work, labels, threads);
}

}  // namespace mmism
