#include "heads/pose_decode.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "src/kernels/activation.h"
#include "src/kernels/topk.h"
#include "src/runtime/check_chw.h"

namespace mmism {
PoseDecoder::PoseDecoder(int h, int w, const PoseDecodeParams& params) : h_(h), w_(w), p_(params) {
  if (h <= 0 || w <= 0 || params.top_k <= 0)
    throw std::invalid_argument("PoseDecoder: sizes and top_k must be positive");
  k_ = std::min(params.top_k, h * w);
}

void PoseDecoder::plan(Work& wk) const {
  const size_t hw = size_t(h_) * w_, J = kJoints, K = size_t(k_);
  for (auto* v : {&wk.sig, &wk.rowmax, &wk.heat, &wk.peak_val}) v->assign(hw, 0.f);
  wk.peak_idx.assign(hw, 0);
  wk.sort_scratch.assign(hw, 0);
  wk.sel.assign(K, 0);
  wk.sel_val.assign(K, 0.f);
  wk.inds.assign(K, 0);
  wk.scores.assign(K, 0.f);
  wk.hp_inds.assign(J * K, 0);
  wk.hp_score.assign(J * K, 0.f);
  wk.hp_x.assign(J * K, 0.f);
  wk.hp_y.assign(J * K, 0.f);
  wk.hp_live.assign(J * K, 0);
  wk.hp_nlive.assign(J, 0);
  wk.boxes.assign(K * 4, 0.f);
  wk.kps.assign(K * 2 * J, 0.f);
}

void PoseDecoder::peaks_topk(const float* raw, Work& wk, int* inds, float* scores) const {
  const int H = h_, W = w_, hw = H * W, K = k_;
  float* sig = wk.sig.data();
  float* rm = wk.rowmax.data();
  float* heat = wk.heat.data();
  std::copy(raw, raw + hw, sig);
  apply_act(Act::Sigmoid, sig, hw, 1);
  // 3x3 max pool, stride 1, padding never wins: separable (max is exact in any order).
  for (int y = 0; y < H; ++y) {
    const float* r = sig + y * W;
    float* o = rm + y * W;
    if (W == 1) {
      o[0] = r[0];
      continue;
    }
    o[0] = std::max(r[0], r[1]);
    for (int x = 1; x + 1 < W; ++x) o[x] = std::max(std::max(r[x - 1], r[x]), r[x + 1]);
    o[W - 1] = std::max(r[W - 2], r[W - 1]);
  }
  for (int y = 0; y < H; ++y) {
    const float* up = rm + std::max(y - 1, 0) * W;
    const float* mid = rm + y * W;
    const float* dn = rm + std::min(y + 1, H - 1) * W;
    const float* v = sig + y * W;
    float* o = heat + y * W;
    for (int x = 0; x < W; ++x) {
      const float m = std::max(std::max(up[x], mid[x]), dn[x]);
      o[x] = v[x] * (m == v[x] ? 1.f : 0.f);  // as heat * (hmax == heat)
    }
  }
  // Top-K over the non-zero cells only: zeros are indistinguishable and, as ties, come in
  // ascending index order after every non-zero value, so they fill any remaining slots.
  int n = 0;
  for (int i = 0; i < hw; ++i) {
    if (heat[i] != 0.f) {  // NaN is kept too
      wk.peak_val[n] = heat[i];
      wk.peak_idx[n] = i;
      ++n;
    }
  }
  const int take = std::min(n, K);
  topk(wk.peak_val.data(), n, take, wk.sel.data(), wk.sel_val.data(), wk.sort_scratch.data());
  for (int k = 0; k < take; ++k) {
    inds[k] = wk.peak_idx[wk.sel[k]];
    scores[k] = wk.sel_val[k];
  }
  for (int i = 0, k = take; k < K; ++i) {
    if (heat[i] == 0.f) {
      inds[k] = i;
      scores[k] = heat[i];
      ++k;
    }
  }
}

void PoseDecoder::decode(const PoseHeadMaps& m, Work& wk, PoseDetection* out, float* det,
                         float* joint_scores) const {
  const int H = h_, W = w_, hw = H * W, K = k_, J = kJoints;
  check_chw(m.hm, 1, H, W, "PoseDecoder", "head hm");
  check_chw(m.wh, 2, H, W, "PoseDecoder", "head wh");
  check_chw(m.reg, 2, H, W, "PoseDecoder", "head reg");
  check_chw(m.hps, 2 * J, H, W, "PoseDecoder", "head hps");
  check_chw(m.hm_hp, J, H, W, "PoseDecoder", "head hm_hp");
  check_chw(m.hp_offset, 2, H, W, "PoseDecoder", "head hp_offset");
  if (wk.inds.size() != size_t(K) || wk.heat.size() != size_t(hw) || wk.hp_nlive.size() != size_t(J))
    throw std::logic_error("PoseDecoder: work not planned");

  // Centres.
  peaks_topk(m.hm.data, wk, wk.inds.data(), wk.scores.data());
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
  for (int j = 0; j < J; ++j) {
    int* inds = &wk.hp_inds[size_t(j) * K];
    float* sc = &wk.hp_score[size_t(j) * K];
    peaks_topk(m.hm_hp.channel(j), wk, inds, sc);
    float* hx = &wk.hp_x[size_t(j) * K];
    float* hy = &wk.hp_y[size_t(j) * K];
    // Masked peaks all sit at (-10000, -10000), so only the first of them can be the nearest
    // (first minimum): the live list holds every unmasked peak and the first masked one, in
    // top-K order, which gives the reference's argmin over all K.
    int* live = &wk.hp_live[size_t(j) * K];
    int n_live = 0;
    bool masked_seen = false;
    for (int k = 0; k < K; ++k) {
      const int ind = inds[k];
      const float x = float(ind % W) + m.hp_offset.channel(0)[ind];
      const float y = float(ind / W) + m.hp_offset.channel(1)[ind];
      const bool ok = sc[k] > p_.joint_threshold;
      sc[k] = ok ? sc[k] : -1.f;
      hx[k] = ok ? x : -10000.f;
      hy[k] = ok ? y : -10000.f;
      if (ok || !masked_seen) live[n_live++] = k;
      masked_seen = masked_seen || !ok;
    }
    wk.hp_nlive[j] = n_live;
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
      const int* live = &wk.hp_live[size_t(j) * K];
      const int n_live = wk.hp_nlive[j];
      auto dist_to = [&](int q) {
        const float dx = rx - hx[q], dy = ry - hy[q];
        return std::sqrt(dx * dx + dy * dy);
      };
      int best = live[0];
      float best_d = dist_to(best);
      for (int i = 1; i < n_live; ++i) {
        const int q = live[i];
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
