// SharedMlp: column tiles through every layer with the pointwise register kernel.
#include "kernels/shared_mlp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kernels/act_packet.h"
#include "kernels/pointwise_kernel.h"
#include "kernels/parallel.h"

namespace mmism {
namespace {

// Columns per tile: a multiple of the pointwise kernel's 48-column register tile (AVX-512) and
// of 64 (nsample); two 128-channel buffers of 192 columns (192 KiB) stay in L2.
constexpr int kTileCols = 192;

int tile_cols(int group) {
  if (group <= 0) return kTileCols;
  // Whole groups per tile so the max can be taken inside the tile.
  return group >= kTileCols ? group : kTileCols / group * group;
}

// Max of n floats, on packets (a scalar max chain would cost a third of the whole MLP).
float max_of(const float* q, int n) {
  using namespace Eigen::internal;
  int j = 0;
  float m = q[0];
  if (n >= kern::kPacket) {
    kern::Packet acc = ploadu<kern::Packet>(q);
    for (j = kern::kPacket; j + kern::kPacket <= n; j += kern::kPacket)
      acc = pmax(acc, ploadu<kern::Packet>(q + j));
    m = predux_max(acc);
  }
  for (; j < n; ++j) m = std::max(m, q[j]);
  return m;
}

}  // namespace

SharedMlp::SharedMlp(const std::vector<Layer>& layers) {
  if (layers.empty()) throw std::invalid_argument("SharedMlp: no layers");
  for (size_t i = 0; i < layers.size(); ++i) {
    const Layer& l = layers[i];
    const std::string id = "SharedMlp layer " + std::to_string(i);
    if (l.in_c <= 0 || l.out_c <= 0) throw std::invalid_argument(id + ": non-positive channels");
    if (i > 0 && layers[i - 1].out_c != l.in_c)
      throw std::invalid_argument(id + ": in_c " + std::to_string(l.in_c) + " != previous out_c " +
                                  std::to_string(layers[i - 1].out_c));
    if (l.weight.size() != size_t(l.in_c) * l.out_c)
      throw std::invalid_argument(id + ": weight has " + std::to_string(l.weight.size()) +
                                  " values, expected " + std::to_string(size_t(l.in_c) * l.out_c));
    if (!l.bias.empty() && l.bias.size() != size_t(l.out_c))
      throw std::invalid_argument(id + ": bias has " + std::to_string(l.bias.size()) + " values");
    std::vector<float> w = l.weight, b = l.bias;
    if (l.bn) fold_batchnorm(*l.bn, w, b, l.out_c);
    if (b.empty()) b.assign(size_t(l.out_c), 0.f);
    Packed p{l.in_c, l.out_c, l.act, std::vector<float>(pointwise::packed_floats(l.out_c, l.in_c)), b};
    pointwise::pack(w.data(), l.out_c, l.in_c, p.w.data());
    layers_.push_back(std::move(p));
    max_c_ = std::max(max_c_, l.out_c);
  }
}

int SharedMlp::in_c() const { return layers_.empty() ? 0 : layers_.front().in_c; }
int SharedMlp::out_c() const { return layers_.empty() ? 0 : layers_.back().out_c; }

double SharedMlp::flops(int64_t n) const {
  double f = 0;
  for (const Packed& l : layers_) f += 2.0 * l.in_c * l.out_c * double(n);
  return f;
}

size_t SharedMlp::scratch_floats(int threads) const {
  // Two ping-pong tile buffers per thread, sized for the widest layer and the widest tile
  // (run_max with a group larger than kTileCols uses one group per tile).
  return size_t(std::max(threads, 1)) * 2 * size_t(max_c_) * size_t(kTileCols);
}

void SharedMlp::run(ConstCHW in, CHW out, float* scratch, int threads) const {
  run_impl(in, 0, out, scratch, threads);
}

void SharedMlp::run_max(ConstCHW in, int group, CHW out, float* scratch, int threads) const {
  if (group <= 0) throw std::invalid_argument("SharedMlp::run_max: group must be positive");
  if (group > kTileCols)
    throw std::invalid_argument("SharedMlp::run_max: group " + std::to_string(group) +
                                " larger than " + std::to_string(kTileCols));
  run_impl(in, group, out, scratch, threads);
}

void SharedMlp::run_impl(ConstCHW in, int group, CHW out, float* scratch, int threads) const {
  if (layers_.empty()) throw std::invalid_argument("SharedMlp: not constructed");
  const int64_t n = in.plane();
  if (in.c != in_c())
    throw std::invalid_argument("SharedMlp: input has " + std::to_string(in.c) + " channels, expected " +
                                std::to_string(in_c()));
  if (out.c != out_c())
    throw std::invalid_argument("SharedMlp: output has " + std::to_string(out.c) +
                                " channels, expected " + std::to_string(out_c()));
  if (group > 0) {
    if (n % group != 0 || out.plane() != n / group)
      throw std::invalid_argument("SharedMlp::run_max: " + std::to_string(n) + " columns in groups of " +
                                  std::to_string(group) + " do not give " + std::to_string(out.plane()) +
                                  " outputs");
  } else if (out.plane() != n) {
    throw std::invalid_argument("SharedMlp: output has " + std::to_string(out.plane()) + " columns, input " +
                                std::to_string(n));
  }
  if (!scratch) throw std::invalid_argument("SharedMlp: scratch required");
  threads = std::max(threads, 1);
  const int T = tile_cols(group);
  const int64_t tiles = (n + T - 1) / T;
  const int L = int(layers_.size());
  const int64_t out_n = out.plane();
  const size_t per_thread = 2 * size_t(max_c_) * size_t(kTileCols);
  const bool par = threads > 1 && tiles > 1;
#pragma omp parallel num_threads(kern::team(threads)) if (par)
  {
    const int nt = kern::team_size(), t = kern::thread_index();
    float* buf[2] = {scratch + size_t(t) * per_thread, scratch + size_t(t) * per_thread + size_t(max_c_) * kTileCols};
    const int64_t i0 = tiles * t / nt, i1 = tiles * (t + 1) / nt;
    for (int64_t ti = i0; ti < i1; ++ti) {
      const int64_t c0 = ti * T;
      const int tw = int(std::min<int64_t>(T, n - c0));
      const float* x = in.data + c0;
      int64_t ldx = n;
      for (int li = 0; li < L; ++li) {
        const Packed& l = layers_[li];
        const bool last = li == L - 1;
        float* y;
        int64_t ldy;
        if (last && group == 0) {  // straight into the output columns
          y = out.data + c0;
          ldy = n;
        } else {
          y = buf[li & 1];
          ldy = tw;
        }
        pointwise::run_columns(l.w.data(), l.b.data(), l.out_c, l.in_c, x, ldx, y, ldy, 0, tw, l.act);
        x = y;
        ldx = ldy;
      }
      if (group > 0) {
        const int gpt = tw / group;
        const int64_t g0 = c0 / group;
        for (int c = 0; c < out_c(); ++c) {
          const float* r = x + c * ldx;
          float* o = out.data + c * out_n + g0;
          for (int gi = 0; gi < gpt; ++gi) o[gi] = max_of(r + gi * group, group);
        }
      }
    }
  }
}

}  // namespace mmism
