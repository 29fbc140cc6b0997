#include "heads/pose_decode.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kernels/topk.h"

namespace mmism {
namespace {

inline float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

// heat = sigmoid(raw) * (maxpool3x3(sigmoid(raw)) == sigmoid(raw)), padding never wins.
void sigmoid_nms(const float* raw, int H, int W, float* sig, float* out) {
  const int n = H * W;
  for (int i = 0; i < n; ++i) sig[i] = sigmoid(raw[i]);
  for (int y = 0; y < H; ++y) {
    const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, H - 1);
    for (int x = 0; x < W; ++x) {
      const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, W - 1);
      float m = -INFINITY;
      for (int yy = y0; yy <= y1; ++yy)
        for (int xx = x0; xx <= x1; ++xx) {
          const float v = sig[yy * W + xx];
          if (v > m || std::isnan(v)) m = v;
        }
      const float v = sig[y * W + x];
      out[y * W + x] = v * (m == v ? 1.f : 0.f);
    }
  }
}

void check_map(ConstCHW m, int c, int h, int w, const char* name) {
  if (!m.data || m.c != c || m.h != h || m.w != w)
    throw std::invalid_argument(std::string("PoseDecoder: head ") + name + " must be " +
                                std::to_string(c) + "x" + std::to_string(h) + "x" + std::to_string(w));
}

}  // namespace

PoseDecoder::PoseDecoder(int h, int w, const PoseDecodeParams& params) : h_(h), w_(w), p_(params) {
  if (h <= 0 || w <= 0 || params.top_k <= 0)
    throw std::invalid_argument("PoseDecoder: sizes and top_k must be positive");
  k_ = std::min(params.top_k, h * w);
}

void PoseDecoder::plan(Work& wk) const {
  const size_t hw = size_t(h_) * w_, J = kJoints, K = size_t(k_);
  wk.heat.assign(2 * hw, 0.f);  // second half: sigmoid before NMS
  wk.heat_hp.assign((J + 1) * hw, 0.f);
  wk.sort_scratch.assign(hw, 0);
  wk.inds.assign(K, 0);
  wk.scores.assign(K, 0.f);
  wk.hp_inds.assign(J * K, 0);
  wk.hp_score.assign(J * K, 0.f);
  wk.hp_x.assign(J * K, 0.f);
  wk.hp_y.assign(J * K, 0.f);
  wk.boxes.assign(K * 4, 0.f);
  wk.kps.assign(K * 2 * J, 0.f);
}

void PoseDecoder::decode(const PoseHeadMaps& m, Work& wk, PoseDetection* out, float* det,
                         float* joint_scores) const {
  const int H = h_, W = w_, hw = H * W, K = k_, J = kJoints;
  check_map(m.hm, 1, H, W, "hm");
  check_map(m.wh, 2, H, W, "wh");
  check_map(m.reg, 2, H, W, "reg");
  check_map(m.hps, 2 * J, H, W, "hps");
  check_map(m.hm_hp, J, H, W, "hm_hp");
  check_map(m.hp_offset, 2, H, W, "hp_offset");
  if (wk.inds.size() != size_t(K) || wk.heat.size() < 2 * size_t(hw))
    throw std::logic_error("PoseDecoder: work not planned");

  // Centres.
  float* sig = wk.heat.data() + hw;
  sigmoid_nms(m.hm.data, H, W, sig, wk.heat.data());
  topk(wk.heat.data(), hw, K, wk.inds.data(), wk.scores.data(), wk.sort_scratch.data());
  for (int k = 0; k < K; ++k) {
    const int ind = wk.inds[k];
    const float xs = float(ind % W), ys = float(ind / W);
    float* kp = &wk.kps[size_t(k) * 2 * J];
    for (int j = 0; j < J; ++j) {
      kp[2 * j] = m.hps.channel(2 * j)[ind] + xs;
      kp[2 * j + 1] = m.hps.channel(2 * j + 1)[ind] + ys;
    }
    const float cx = xs + m.reg.channel(0)[ind], cy = ys + m.reg.channel(1)[ind];
    const float bw = m.wh.channel(0)[ind], bh = m.wh.channel(1)[ind];
    float* b = &wk.boxes[size_t(k) * 4];
    b[0] = cx - bw / 2;
    b[1] = cy - bh / 2;
    b[2] = cx + bw / 2;
    b[3] = cy + bh / 2;
  }

  // Joint peaks: top-K per joint; peaks not above the threshold are pushed far away.
  float* sig_hp = wk.heat_hp.data() + size_t(J) * hw;
  for (int j = 0; j < J; ++j) {
    float* heat = wk.heat_hp.data() + size_t(j) * hw;
    sigmoid_nms(m.hm_hp.channel(j), H, W, sig_hp, heat);
    int* inds = &wk.hp_inds[size_t(j) * K];
    float* sc = &wk.hp_score[size_t(j) * K];
    topk(heat, hw, K, inds, sc, wk.sort_scratch.data());
    float* hx = &wk.hp_x[size_t(j) * K];
    float* hy = &wk.hp_y[size_t(j) * K];
    for (int k = 0; k < K; ++k) {
      const int ind = inds[k];
      const float x = float(ind % W) + m.hp_offset.channel(0)[ind];
      const float y = float(ind / W) + m.hp_offset.channel(1)[ind];
      const bool ok = sc[k] > p_.joint_threshold;
      sc[k] = ok ? sc[k] : -1.f;
      hx[k] = ok ? x : -10000.f;
      hy[k] = ok ? y : -10000.f;
    }
  }

  const float s = float(p_.output_stride);
  for (int k = 0; k < K; ++k) {
    const float* b = &wk.boxes[size_t(k) * 4];
    const float l = b[0], t = b[1], r = b[2], bt = b[3];
    const float limit = std::max(bt - t, r - l) * p_.snap_ratio;
    PoseDetection& d = out[k];
    d.x1 = l * s;
    d.y1 = t * s;
    d.x2 = r * s;
    d.y2 = bt * s;
    d.score = wk.scores[k];
    const float* kp = &wk.kps[size_t(k) * 2 * J];
    for (int j = 0; j < J; ++j) {
      const float rx = kp[2 * j], ry = kp[2 * j + 1];
      const float* hx = &wk.hp_x[size_t(j) * K];
      const float* hy = &wk.hp_y[size_t(j) * K];
      // Nearest peak, first minimum on ties (torch min over dim).
      auto dist_to = [&](int q) {
        const float dx = rx - hx[q], dy = ry - hy[q];
        return std::sqrt(dx * dx + dy * dy);
      };
      int best = 0;
      float best_d = dist_to(0);
      for (int q = 1; q < K; ++q) {
        const float dq = dist_to(q);
        if (dq < best_d) {
          best_d = dq;
          best = q;
        }
      }
      const float sx = hx[best], sy = hy[best], sc = wk.hp_score[size_t(j) * K + best];
      const bool keep_regressed = sx < l || sx > r || sy < t || sy > bt || sc < p_.joint_threshold ||
                                  best_d > limit;
      const float x = keep_regressed ? rx : sx, y = keep_regressed ? ry : sy;
      d.kps[2 * j] = x * s;
      d.kps[2 * j + 1] = y * s;
      d.kp_scores[j] = keep_regressed ? 0.f : sc;
    }
    if (det) {
      float* row = det + size_t(k) * kDetCols;
      row[0] = d.x1;
      row[1] = d.y1;
      row[2] = d.x2;
      row[3] = d.y2;
      row[4] = d.score;
      for (int i = 0; i < 2 * J; ++i) row[5 + i] = d.kps[i];
      row[kDetCols - 1] = 0.f;  // class (single class: person)
    }
    if (joint_scores)
      for (int j = 0; j < J; ++j) joint_scores[size_t(k) * J + j] = d.kp_scores[j];
  }
}

}  // namespace mmism
