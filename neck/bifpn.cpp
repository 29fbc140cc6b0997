#include "neck/bifpn.h"

#include <algorithm>
#include <stdexcept>

#include "src/kernels/weighted_fusion.h"
#include "src/layers/load_layers.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace {

constexpr int C = BiFPN::kChannels;
// Node names in evaluation order and their number of fused inputs (docs/model.md §3).
constexpr const char* kNodeNames[6] = {"up4", "up3", "up2", "down3", "down4", "down5"};
constexpr int kNodeInputs[6] = {2, 2, 2, 3, 3, 2};
constexpr float kFuseEps = 1e-4f;
constexpr float kBnEps = 1e-3f;

// Threads for the work of one level: levels below 2^15 activations (P4, P5 at 192x256) run
// on the calling thread.
int level_threads(int h, int w, int threads) {
  return int64_t(C) * h * w >= (int64_t(1) << 15) ? threads : 1;
}

}  // namespace

BiFPN::BiFPN(const WeightsFile& w, const std::string& prefix, const std::array<int, kLevels>& in_c,
             int h2, int w2)
    : in_c_(in_c) {
  if (h2 % 8 != 0 || w2 % 8 != 0 || h2 <= 0 || w2 <= 0)
    throw std::invalid_argument("BiFPN: P2 size must be positive multiples of 8");
  for (int l = 0; l < kLevels; ++l) {
    h_[l] = h2 >> l;
    w_[l] = w2 >> l;
    lateral_[l] = load_conv(w, prefix + "lateral." + std::to_string(l) + ".0", Bias::Yes,
                            prefix + "lateral." + std::to_string(l) + ".1",
                            conv_spec(in_c[l], C, 1), kBnEps);
    flops_ += lateral_[l].flops(h_[l], w_[l]);
    scratch_ = std::max(scratch_, lateral_[l].scratch_floats(h_[l], w_[l]));
  }
  // Node output level: up4 -> P4, up3 -> P3, up2 -> P2, down3 -> P3, down4 -> P4, down5 -> P5.
  constexpr int kNodeLevel[6] = {2, 1, 0, 1, 2, 3};
  cells_.resize(kCells);
  for (int r = 0; r < kCells; ++r) {
    const std::string cp = prefix + "cells." + std::to_string(r) + ".";
    for (int n = 0; n < 6; ++n) {
      Node& node = cells_[r].nodes[n];
      const std::string np = cp + kNodeNames[n];
      std::vector<float> raw = w.floats(cp + "w_" + kNodeNames[n], {kNodeInputs[n]});
      float sum = 0.f;
      for (float& v : raw) {
        v = v > 0.f ? v : 0.f;
        sum += v;
      }
      for (float& v : raw) v /= (sum + kFuseEps);
      node.weights = raw;
      node.dw = load_conv(w, np + ".dw", Bias::No, "", conv_spec(C, C, 3, Act::None, 1, C));
      node.pw = load_conv(w, np + ".pw", Bias::Yes, np + ".bn", conv_spec(C, C, 1), kBnEps);
      const int l = kNodeLevel[n];
      flops_ += node.dw.flops(h_[l], w_[l]) + node.pw.flops(h_[l], w_[l]);
      scratch_ = std::max({scratch_, node.dw.scratch_floats(h_[l], w_[l]),
                           node.pw.scratch_floats(h_[l], w_[l])});
    }
  }
}

void BiFPN::plan(Work& work) const {
  for (int l = 0; l < kLevels; ++l) {
    work.pa[l].resize({1, C, h_[l], w_[l]});
    work.pb[l].resize({1, C, h_[l], w_[l]});
  }
  work.t4.resize({1, C, h_[2], w_[2]});
  work.t3.resize({1, C, h_[1], w_[1]});
  work.fused.resize({1, C, h_[0], w_[0]});
  work.dw.resize({1, C, h_[0], w_[0]});
  for (Tensor* t : {&work.t4, &work.t3, &work.fused, &work.dw}) t->fill(0.f);
  for (int l = 0; l < kLevels; ++l) {
    work.pa[l].fill(0.f);
    work.pb[l].fill(0.f);
  }
}

void BiFPN::run_node(const Node& n, std::initializer_list<Source> srcs, CHW out, Work& work,
                     float* scratch, int threads) const {
  const int H = out.h, W = out.w;
  CHW fused{work.fused.data(), C, H, W};
  FusionInput in[3];
  int ns = 0;
  for (const Source& s : srcs) {
    if (ns == 3 || ns == int(n.weights.size())) throw std::logic_error("BiFPN: more fusion inputs than weights");
    in[ns] = {s.x, s.how, n.weights[ns]};
    ++ns;
  }
  // Threads pay only on the big levels: on P4 / P5 a whole node is a few tens of
  // microseconds, less than what a fork/join costs when the machine is busy.
  const int nt = level_threads(H, W, threads);
  weighted_fusion(in, ns, fused, Act::SiLU, nt);  // swish of the fusion, as docs/model.md §3
  CHW dwv{work.dw.data(), C, H, W};
  n.dw.run(fused, dwv, scratch, nt);
  n.pw.run(dwv, out, scratch, nt);
}

void BiFPN::run_cell(const Cell& cell, const std::array<ConstCHW, kLevels>& p,
                     const std::array<CHW, kLevels>& o, Work& work, float* scratch,
                     int threads) const {
  CHW t4{work.t4.data(), C, h_[2], w_[2]};
  CHW t3{work.t3.data(), C, h_[1], w_[1]};
  run_node(cell.nodes[0], {{p[2], Resample::Same}, {p[3], Resample::NearestUp2}}, t4, work, scratch, threads);
  run_node(cell.nodes[1], {{p[1], Resample::Same}, {t4, Resample::NearestUp2}}, t3, work, scratch, threads);
  run_node(cell.nodes[2], {{p[0], Resample::Same}, {t3, Resample::NearestUp2}}, o[0], work, scratch, threads);
  run_node(cell.nodes[3], {{p[1], Resample::Same}, {t3, Resample::Same}, {o[0], Resample::MaxPool3s2}}, o[1],
           work, scratch, threads);
  run_node(cell.nodes[4], {{p[2], Resample::Same}, {t4, Resample::Same}, {o[1], Resample::MaxPool3s2}}, o[2],
           work, scratch, threads);
  run_node(cell.nodes[5], {{p[3], Resample::Same}, {o[2], Resample::MaxPool3s2}}, o[3], work, scratch, threads);
}

void BiFPN::run(const std::array<ConstCHW, kLevels>& in, const std::array<CHW, kLevels>& out,
                Work& work, float* scratch, int threads) const {
  for (int l = 0; l < kLevels; ++l) {
    if (in[l].c != in_c_[l] || in[l].h != h_[l] || in[l].w != w_[l] || out[l].c != C ||
        out[l].h != h_[l] || out[l].w != w_[l])
      throw std::invalid_argument("BiFPN::run: level " + std::to_string(l + 2) + " has the wrong size");
  }
  if (work.fused.numel() < int64_t(C) * h_[0] * w_[0]) throw std::logic_error("BiFPN: work not planned");
  auto set = [&](std::array<Tensor, kLevels>& t) {
    std::array<CHW, kLevels> v;
    for (int l = 0; l < kLevels; ++l) v[l] = CHW{t[l].data(), C, h_[l], w_[l]};
    return v;
  };
  std::array<CHW, kLevels> a = set(work.pa), b = set(work.pb);
  std::array<CHW, kLevels> cur = kCells == 0 ? out : a;
  for (int l = 0; l < kLevels; ++l)
    lateral_[l].run(in[l], cur[l], scratch, level_threads(h_[l], w_[l], threads));
  for (int r = 0; r < kCells; ++r) {
    std::array<CHW, kLevels> dst = r == kCells - 1 ? out : (cur[0].data == a[0].data ? b : a);
    std::array<ConstCHW, kLevels> src;
    for (int l = 0; l < kLevels; ++l) src[l] = cur[l];
    run_cell(cells_[r], src, dst, work, scratch, threads);
    cur = dst;
  }
}

}  // namespace mmism
