#include "heads/depth_head.h"

#include <algorithm>
#include <stdexcept>

#include "src/kernels/elementwise.h"
#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

constexpr int kDec[5] = {16, 32, 64, 128, 256};
// Levels with at most this many pixels before the upsample run the phases as four convs (at
// 192x256: upconv4 6x8, upconv3 12x16, upconv2 24x32); larger ones as one joint conv.
constexpr int kSplitMaxPixels = 24 * 32;

// conv_spec with the decoder's own padding: reflection for the 3x3 convs, none for the 2x2
// phase convs.
Conv2d::Spec spec(int in_c, int out_c, int k, int pad, PadMode mode, Act act) {
  Conv2d::Spec s = conv_spec(in_c, out_c, k, act);
  s.pad = pad;
  s.pad_mode = mode;
  return s;
}

// Kernel rows (cols) of the 3x3 that land on tap r of phase a: output row 2y+a reads upsampled
// rows 2y+a-1 .. 2y+a+1, i.e. source rows y-1+a+r for r in {0, 1}.
constexpr int kTapBegin[2][2] = {{0, 1}, {0, 2}};  // [a][r] first kernel row
constexpr int kTapEnd[2][2] = {{1, 3}, {2, 3}};    // [a][r] one past the last

// src (c x h x w) -> dst (c x (h+2) x (w+2)) with a 1-pixel edge-replicated border, split in
// contiguous row ranges across the team. Rows, not channels: upconv{i}_0 splits its output by
// rows too, so each thread copies mostly rows its own core has just written (on one thread,
// half the map comes from the other core: at 2 threads the copy took 4x its 1-thread time).
void pad_replicate(ConstCHW src, CHW dst, int threads) {
  const int h = src.h, w = src.w, W = w + 2, rows = h + 2;
  const int nt = dst.numel() >= kern::kParallelMinElems ? std::min(threads, rows) : 1;
  kern::parallel(nt, [&](int t, int n) {
    const int u0 = rows * t / n, u1 = rows * (t + 1) / n;
    for (int c = 0; c < src.c; ++c) {
      const float* s = src.channel(c);
      float* d = dst.channel(c);
      for (int u = u0; u < u1; ++u) {
        const float* row = s + int64_t(std::min(std::max(u - 1, 0), h - 1)) * w;
        float* o = d + int64_t(u) * W;
        o[0] = row[0];
        std::copy(row, row + w, o + 1);
        o[w + 1] = row[w - 1];
      }
    }
  });
}

// dst[ab] (c x (h+1) x (w+1), four of them back to back) = window at offset (a, b) of src padded
// by one edge-replicated pixel: dst[ab][u][v] = src[clamp(u+a-1)][clamp(v+b-1)]. On the calling
// thread: these maps are small (at most 24x32), and splitting their short rows across threads
// measured slower at 2 threads (0.06 -> 0.1 ms at 24x32 and 12x16).
void phase_windows(ConstCHW src, float* dst) {
  const int h = src.h, w = src.w, W = w + 1;
  const int64_t win = int64_t(src.c) * (h + 1) * W;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) {
      float* d0 = dst + (2 * a + b) * win;
      for (int c = 0; c < src.c; ++c) {
        const float* s = src.channel(c);
        float* d = d0 + int64_t(c) * (h + 1) * W;
        for (int u = 0; u <= h; ++u) {
          const float* row = s + int64_t(std::min(std::max(u + a - 1, 0), h - 1)) * w;
          float* o = d + int64_t(u) * W;
          if (b == 0) {
            o[0] = row[0];
            std::copy(row, row + w, o + 1);
          } else {
            std::copy(row, row + w, o);
            o[w] = row[w - 1];
          }
        }
      }
    }
}

// one(o) for every output channel o < d, split over threads when the map is large enough.
template <class PerChannel>
void for_each_channel(int d, const CHW& out, int threads, PerChannel&& one) {
  const int nt = threads > 1 && out.numel() >= (int64_t(1) << 15) ? threads : 1;
  kern::parallel_for(nt, d, [&](int64_t o) { one(int(o)); });
}

// Split form: out[o][2y+a][2x+b] = elu(out (if accumulate) + q[ab][o][y][x]), q = 4 x d x h x w.
void interleave_split_elu(const float* q, CHW out, int d, bool accumulate, int threads) {
  const int h = out.h / 2, w = out.w / 2;
  const int64_t phase = int64_t(d) * h * w;
  for_each_channel(d, out, threads, [&](int o) {
    float* oc = out.channel(o);
    for (int y = 0; y < h; ++y)
      for (int a = 0; a < 2; ++a) {
        const float* q0 = q + (2 * a) * phase + (int64_t(o) * h + y) * w;
        interleave_add_elu_row(oc + int64_t(2 * y + a) * out.w, q0, q0 + phase, w, accumulate);
      }
  });
}

// out[o][2y+a][2x+b] = elu(out[o][2y+a][2x+b] (if accumulate) + q[(2a+b)*d + o][y+a][x+b]) for
// o < d (q is 4d x (h+1) x (w+1)). The ELU runs on each row while it is in L1 instead of as a
// separate pass over the full-size map (bitwise the same: apply_act is element-wise).
void interleave_phases_elu(ConstCHW q, CHW out, int d, bool accumulate, int threads) {
  const int h = out.h / 2, w = out.w / 2, qw = q.w;
  for_each_channel(d, out, threads, [&](int o) {
    float* oc = out.channel(o);
    for (int y = 0; y < h; ++y)
      for (int a = 0; a < 2; ++a) {
        const float* q0 = q.channel((2 * a) * d + o) + int64_t(y + a) * qw;
        const float* q1 = q.channel((2 * a + 1) * d + o) + int64_t(y + a) * qw + 1;
        interleave_add_elu_row(oc + int64_t(2 * y + a) * out.w, q0, q1, w, accumulate);
      }
  });
}

}  // namespace

DepthHead::DepthHead(const WeightsFile& w, const std::string& prefix,
                     const std::array<int, kLevels>& enc_c, const std::array<int, kLevels>& enc_h,
                     const std::array<int, kLevels>& enc_w, float min_depth, float max_depth)
    : enc_c_(enc_c), enc_h_(enc_h), enc_w_(enc_w) {
  for (int i = 0; i < kLevels; ++i) dec_c_[i] = kDec[i];
  for (int i = 1; i < kLevels; ++i)
    if (enc_h[i - 1] != 2 * enc_h[i] || enc_w[i - 1] != 2 * enc_w[i])
      throw std::invalid_argument("DepthHead: each encoder level must halve the previous one");
  if (enc_h[4] < 2 || enc_w[4] < 2) throw std::invalid_argument("DepthHead: E4 must be at least 2x2");
  if (!(min_depth > 0.f) || !(max_depth > min_depth))
    throw std::invalid_argument("DepthHead: need 0 < min_depth < max_depth");
  // Monodepth2 disp_to_depth in float: min_disp + (max_disp - min_disp) * disp.
  min_disp_ = float(1.0 / double(max_depth));
  disp_range_ = float(1.0 / double(min_depth) - 1.0 / double(max_depth));
  for (int i = kLevels - 1; i >= 0; --i) {
    Level& L = lv_[i];
    const std::string p = prefix + "upconv" + std::to_string(i);
    L.d = dec_c_[i];
    L.skip_c = i > 0 ? enc_c[i - 1] : 0;
    L.h = enc_h[i];
    L.w = enc_w[i];
    const int cin0 = i == 4 ? enc_c[4] : dec_c_[i + 1];
    L.up0 = load_conv(w, p + "_0.conv", Bias::Yes, "", spec(cin0, L.d, 3, 1, PadMode::Reflect, Act::ELU));

    // upconv{i}_1: [d, d + skip_c, 3, 3] -> phases of the upsampled part, and the skip part.
    const int d = L.d, cin1 = d + L.skip_c;
    const std::vector<float> wt = w.floats(p + "_1.conv.weight", {d, cin1, 3, 3});
    const std::vector<float> bias = w.floats(p + "_1.conv.bias", {d});
    std::vector<float> wp(size_t(4) * d * d * 4), bp(size_t(4) * d);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int o = 0; o < d; ++o) {
          const int po = (2 * a + b) * d + o;
          bp[po] = bias[o];
          for (int c = 0; c < d; ++c)
            for (int r = 0; r < 2; ++r)
              for (int s = 0; s < 2; ++s) {
                double acc = 0;
                for (int kr = kTapBegin[a][r]; kr < kTapEnd[a][r]; ++kr)
                  for (int kc = kTapBegin[b][s]; kc < kTapEnd[b][s]; ++kc)
                    acc += wt[((size_t(o) * cin1 + c) * 3 + kr) * 3 + kc];
                wp[((size_t(po) * d + c) * 2 + r) * 2 + s] = float(acc);
              }
        }
    L.split = L.h * L.w <= kSplitMaxPixels;
    if (L.split) {
      const size_t per = size_t(d) * d * 4;
      for (int ab = 0; ab < 4; ++ab)
        L.phase_ab[ab] = Conv2d(spec(d, d, 2, 0, PadMode::Zero, Act::None),
                                std::vector<float>(wp.begin() + ab * per, wp.begin() + (ab + 1) * per),
                                std::vector<float>(bp.begin() + ab * d, bp.begin() + (ab + 1) * d));
    } else if (L.skip_c == 0) {
      L.fused = true;
      L.phase_fused = PhaseUpConv(d, d, wp, bp);
    } else {
      L.phase = Conv2d(spec(d, 4 * d, 2, 0, PadMode::Zero, Act::None), wp, bp);
    }
    if (L.skip_c > 0) {
      std::vector<float> ws(size_t(d) * L.skip_c * 9);
      for (int o = 0; o < d; ++o)
        std::copy(wt.begin() + (size_t(o) * cin1 + d) * 9, wt.begin() + (size_t(o) + 1) * cin1 * 9,
                  ws.begin() + size_t(o) * L.skip_c * 9);
      L.skip = Conv2d(spec(L.skip_c, d, 3, 1, PadMode::Reflect, Act::None), ws, {});
    }
    const int H = 2 * L.h, W = 2 * L.w;
    const double phase_flops = L.split   ? 4 * L.phase_ab[0].flops(L.h + 1, L.w + 1)
                               : L.fused ? L.phase_fused.flops(L.h, L.w)
                                         : L.phase.flops(L.h + 2, L.w + 2);
    const size_t phase_scratch = L.split   ? L.phase_ab[0].scratch_floats(L.h + 1, L.w + 1)
                                 : L.fused ? L.phase_fused.scratch_floats(L.h, L.w)
                                           : L.phase.scratch_floats(L.h + 2, L.w + 2);
    flops_ += L.up0.flops(L.h, L.w) + phase_flops + (L.skip_c > 0 ? L.skip.flops(H, W) : 0.0);
    scratch_ = std::max({scratch_, L.up0.scratch_floats(L.h, L.w), phase_scratch,
                         L.skip_c > 0 ? L.skip.scratch_floats(H, W) : size_t(0)});
    x0_floats_ = std::max(x0_floats_, size_t(d) * L.h * L.w);
    pad_floats_ = std::max(pad_floats_, L.split ? size_t(4) * d * (L.h + 1) * (L.w + 1)
                                                : size_t(d) * (L.h + 2) * (L.w + 2));
    q_floats_ = std::max(q_floats_, L.split   ? size_t(4) * d * L.h * L.w
                                    : L.fused ? size_t(0)
                                              : size_t(4) * d * (L.h + 1) * (L.w + 1));
    x1_floats_ = std::max(x1_floats_, size_t(d) * H * W);
  }
  disp_ = load_conv(w, prefix + "dispconv0.conv", Bias::Yes, "", spec(dec_c_[0], 1, 3, 1, PadMode::Reflect, Act::Sigmoid));
  // dispconv1..3 are the decoder's coarser outputs, used in training only.
  for (const char* s : {"1", "2", "3"})
    for (const char* t : {".conv.weight", ".conv.bias"}) w.skip(prefix + "dispconv" + s + t);
  flops_ += disp_.flops(out_height(), out_width());
  scratch_ = std::max(scratch_, disp_.scratch_floats(out_height(), out_width()));
}

void DepthHead::plan(Work& work) const {
  work.x0.resize({int64_t(x0_floats_)});
  work.pad.resize({int64_t(pad_floats_)});
  work.q.resize({int64_t(q_floats_)});
  work.x1.resize({int64_t(x1_floats_)});
  for (Tensor* t : {&work.x0, &work.pad, &work.q, &work.x1}) t->fill(0.f);
}

void DepthHead::run(const std::array<ConstCHW, kLevels>& e, Work& work, CHW disp0, CHW depth,
                    float* scratch, int threads) const {
  for (int i = 0; i < kLevels; ++i)
    if (!e[i].data || e[i].c != enc_c_[i] || e[i].h != enc_h_[i] || e[i].w != enc_w_[i])
      throw std::invalid_argument("DepthHead::run: E" + std::to_string(i) + " has the wrong size");
  const int oh = out_height(), ow = out_width();
  if (disp0.c != 1 || disp0.h != oh || disp0.w != ow || depth.c != 1 || depth.h != oh || depth.w != ow)
    throw std::invalid_argument("DepthHead::run: disp0 / depth must be 1x" + std::to_string(oh) + "x" +
                                std::to_string(ow));
  if (work.x1.numel() < int64_t(x1_floats_)) throw std::logic_error("DepthHead: work not planned");

  ConstCHW x = e[4];
  for (int i = kLevels - 1; i >= 0; --i) {
    const Level& L = lv_[i];
    CHW x0{work.x0.data(), L.d, L.h, L.w};
    L.up0.run(x, x0, scratch, threads);
    CHW x1{work.x1.data(), L.d, 2 * L.h, 2 * L.w};
    if (L.split) {
      phase_windows(x0, work.pad.data());
      const int64_t win = int64_t(L.d) * (L.h + 1) * (L.w + 1), ph = int64_t(L.d) * L.h * L.w;
      for (int ab = 0; ab < 4; ++ab)
        L.phase_ab[ab].run(ConstCHW(work.pad.data() + ab * win, L.d, L.h + 1, L.w + 1),
                           CHW{work.q.data() + ab * ph, L.d, L.h, L.w}, scratch, threads);
      if (L.skip_c > 0) L.skip.run(e[i - 1], x1, scratch, threads);
      interleave_split_elu(work.q.data(), x1, L.d, L.skip_c > 0, threads);
    } else if (L.fused) {
      CHW pad{work.pad.data(), L.d, L.h + 2, L.w + 2};
      pad_replicate(x0, pad, threads);
      L.phase_fused.run(pad, x1, scratch, threads);
    } else {
      CHW pad{work.pad.data(), L.d, L.h + 2, L.w + 2};
      pad_replicate(x0, pad, threads);
      CHW q{work.q.data(), 4 * L.d, L.h + 1, L.w + 1};
      L.phase.run(pad, q, scratch, threads);
      if (L.skip_c > 0) L.skip.run(e[i - 1], x1, scratch, threads);
      interleave_phases_elu(q, x1, L.d, L.skip_c > 0, threads);
    }
    x = x1;
  }
  disp_.run(x, disp0, scratch, threads);
  const int64_t n = disp0.numel();
  const float mn = min_disp_, range = disp_range_;
  for (int64_t i = 0; i < n; ++i) depth.data[i] = 1.f / (mn + range * disp0.data[i]);
}

}  // namespace mmism
