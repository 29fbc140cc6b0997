#include "heads/egomotion_head.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "src/kernels/elementwise.h"
#include "src/layers/load_layers.h"

namespace mmism {
namespace {
constexpr int kCh = 256;
}  // namespace

EgoMotionHead::EgoMotionHead(const WeightsFile& w, const std::string& prefix, int in_c, int h, int wd)
    : in_c_(in_c), h_(h), w_(wd) {
  squeeze_ = load_conv(w, prefix + "squeeze", Bias::Yes, "", conv_spec(in_c, kCh, 1, Act::ReLU));
  pose0_ = load_conv(w, prefix + "pose0", Bias::Yes, "", conv_spec(2 * kCh, kCh, 3, Act::ReLU));
  pose1_ = load_conv(w, prefix + "pose1", Bias::Yes, "", conv_spec(kCh, kCh, 3, Act::ReLU));
  pose2_ = load_conv(w, prefix + "pose2", Bias::Yes, "", conv_spec(kCh, 6, 1, Act::None));
  for (const Conv2d* c : {&squeeze_, &pose0_, &pose1_, &pose2_}) {
    flops_ += c->flops(h, wd);
    scratch_ = std::max(scratch_, c->scratch_floats(h, wd));
  }
}

void EgoMotionHead::plan(Work& work) const {
  work.cat.resize({1, 2 * kCh, h_, w_});
  work.prev.resize({1, kCh, h_, w_});
  work.h0.resize({1, kCh, h_, w_});
  work.h1.resize({1, kCh, h_, w_});
  work.p.resize({1, 6, h_, w_});
  for (Tensor* t : {&work.cat, &work.prev, &work.h0, &work.h1, &work.p}) t->fill(0.f);
  work.has_prev = false;
}

bool EgoMotionHead::run(ConstCHW f, Work& work, float* pose, float* scratch, int threads) const {
  if (f.c != in_c_ || f.h != h_ || f.w != w_)
    throw std::invalid_argument("EgoMotionHead::run: features have the wrong size");
  if (work.cat.numel() != int64_t(2) * kCh * h_ * w_) throw std::logic_error("EgoMotionHead: work not planned");
  const int64_t plane = int64_t(h_) * w_;
  CHW cur{work.cat.data() + kCh * plane, kCh, h_, w_};
  squeeze_.run(f, cur, scratch, threads);
  bool done = false;
  if (work.has_prev) {
    std::memcpy(work.cat.data(), work.prev.data(), sizeof(float) * size_t(kCh * plane));
    CHW cat{work.cat.data(), 2 * kCh, h_, w_};
    CHW h0{work.h0.data(), kCh, h_, w_}, h1{work.h1.data(), kCh, h_, w_}, p{work.p.data(), 6, h_, w_};
    pose0_.run(cat, h0, scratch, threads);
    pose1_.run(h0, h1, scratch, threads);
    pose2_.run(h1, p, scratch, threads);
    // x.mean(3).mean(2) as the reference: mean over W per row, then over H.
    for (int c = 0; c < 6; ++c) {
      const float* pc = p.channel(c);
      float acc = 0.f;
      for (int y = 0; y < h_; ++y) {
        float row = 0.f;
        for (int x = 0; x < w_; ++x) row += pc[y * w_ + x];
        acc += row / float(w_);
      }
      pose[c] = 0.01f * (acc / float(h_));
    }
    done = true;
  }
  std::memcpy(work.prev.data(), cur.data, sizeof(float) * size_t(kCh * plane));
  work.has_prev = true;
  return done;
}

void EgoMotionHead::copy_previous(const Work& work, std::vector<float>& out) {
  out.clear();
  if (work.has_prev) out.assign(work.prev.data(), work.prev.data() + work.prev.numel());
}

bool EgoMotionHead::set_previous(Work& work, const std::vector<float>& in) {
  if (in.empty()) {
    work.has_prev = false;
    return true;
  }
  if (int64_t(in.size()) != work.prev.numel()) return false;
  std::memcpy(work.prev.data(), in.data(), sizeof(float) * in.size());
  work.has_prev = true;
  return true;
}

}  // namespace mmism
