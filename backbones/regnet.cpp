#include "backbones/regnet.h"

#include <algorithm>
#include <stdexcept>

#include "src/kernels/bottleneck.h"
#include "src/kernels/subsample.h"
#include "src/layers/load_layers.h"
#include "src/runtime/check_chw.h"

namespace mmism {
namespace {

// regnet_x_400mf: BlockParams.from_init_params(depth=22, w_0=24, w_a=24.48, w_m=2.54,
// group_width=16) gives these stage widths and depths; bottleneck multiplier 1, stride 2.
constexpr int kStemWidth = 32;
constexpr int kWidths[4] = {32, 64, 160, 400};
constexpr int kDepths[4] = {1, 2, 7, 12};
constexpr int kGroupWidth = 16;
// Blocks whose output has at least this many rows run by bands of rows, the others by groups:
// on the smaller maps (stages 3-4) everything is in L2 already, and the bands' split over
// threads would recompute too many of f.a's rows.
constexpr int kMinBandRows = 24;
// The scratch holds the band buffers of this many threads (bottleneck_rows uses no more).
constexpr int kBandThreads = 8;
constexpr int kMaxDepth = 12;  // of kDepths: the blocks of a chained stage fit on the stack
static_assert(kDepths[0] <= kMaxDepth && kDepths[1] <= kMaxDepth && kDepths[2] <= kMaxDepth &&
              kDepths[3] <= kMaxDepth, "kMaxDepth is the deepest stage");

BottleneckConvs convs_of(const Conv2d& a, const Conv2d& b, const Conv2d& c, bool proj) {
  return BottleneckConvs{&a, &b, &c, proj};
}

}  // namespace

RegNetX400MF::RegNetX400MF(const WeightsFile& w, const std::string& prefix, int in_h, int in_w)
    : in_h_(in_h), in_w_(in_w) {
  if (in_h <= 0 || in_w <= 0 || in_h % 32 != 0 || in_w % 32 != 0)
    throw std::invalid_argument("RegNetX400MF: input size must be positive multiples of 32");
  int level = 0;  // the level whose convs are being loaded (0 = stem)
  auto track = [&](const Conv2d& conv, int h, int wd) {
    scratch_ = std::max(scratch_, conv.scratch_floats(h, wd));
    flops_ += conv.flops(h, wd);
    level_flops_[level] += conv.flops(h, wd);
  };

  stem_ = load_conv(w, prefix + "stem.0", Bias::No, prefix + "stem.1", conv_spec(3, kStemWidth, 3, Act::ReLU, 2));
  track(stem_, in_h, in_w);
  level_c_[0] = kStemWidth;
  level_h_[0] = stem_.out_h(in_h);
  level_w_[0] = stem_.out_w(in_w);

  int c_in = kStemWidth, h = level_h_[0], wd = level_w_[0];
  size_t ping_rows = 0, ping_groups = 0;  // the largest ping of the stages by rows / by groups
  stages_.resize(4);
  for (int s = 0; s < 4; ++s) {
    level = s + 1;
    const int c_out = kWidths[s];
    size_t stage_ping = 0;
    for (int i = 0; i < kDepths[s]; ++i) {
      Block b;
      b.c_in = i == 0 ? c_in : c_out;
      b.c_out = c_out;
      b.w_b = c_out;  // bottleneck multiplier 1
      b.stride = i == 0 ? 2 : 1;
      b.proj = b.c_in != b.c_out || b.stride != 1;
      b.in_h = h;
      b.in_w = wd;
      const std::string p = prefix + "trunk_output.block" + std::to_string(s + 1) + ".block" +
                            std::to_string(s + 1) + "-" + std::to_string(i) + ".";
      const int groups = b.w_b / kGroupWidth;
      b.a = load_conv(w, p + "f.a.0", Bias::No, p + "f.a.1", conv_spec(b.c_in, b.w_b, 1, Act::ReLU));
      b.b = load_conv(w, p + "f.b.0", Bias::No, p + "f.b.1", conv_spec(b.w_b, b.w_b, 3, Act::ReLU, b.stride, groups));
      b.out_h = b.b.out_h(h);
      b.out_w = b.b.out_w(wd);
      if (b.proj) {
        std::vector<float> wc, bc, wp, bp;
        load_folded_conv1x1(w, p + "f.c.0", Bias::No, p + "f.c.1", b.w_b, c_out, wc, bc);
        load_folded_conv1x1(w, p + "proj.0", Bias::No, p + "proj.1", b.c_in, c_out, wp, bp);
        const int k = b.w_b + b.c_in;
        std::vector<float> wt(size_t(c_out) * k), bias(c_out);
        for (int o = 0; o < c_out; ++o) {
          std::copy(wc.begin() + size_t(o) * b.w_b, wc.begin() + size_t(o + 1) * b.w_b,
                    wt.begin() + size_t(o) * k);
          std::copy(wp.begin() + size_t(o) * b.c_in, wp.begin() + size_t(o + 1) * b.c_in,
                    wt.begin() + size_t(o) * k + b.w_b);
          bias[o] = bc[o] + bp[o];
        }
        b.c = Conv2d(conv_spec(k, c_out, 1, Act::ReLU), wt, bias);
        stacked_floats_ = std::max(stacked_floats_, size_t(k) * b.out_h * b.out_w);
      } else {
        // ReLU after the residual, which run_residual adds in the conv's epilogue.
        b.c = load_conv(w, p + "f.c.0", Bias::No, p + "f.c.1", conv_spec(b.w_b, c_out, 1, Act::ReLU));
        stacked_floats_ = std::max(stacked_floats_, size_t(b.w_b) * b.out_h * b.out_w);
      }
      const BottleneckConvs convs = convs_of(b.a, b.b, b.c, b.proj);
      b.one_kernel = bottleneck_supports(convs, h, wd);
      b.by_rows = b.one_kernel && b.out_h >= kMinBandRows;
      if (b.by_rows) band_slot_ = std::max(band_slot_, bottleneck_rows_thread_floats(convs, h, wd));
      if (b.one_kernel && !b.by_rows)
        groups_floats_ = std::max(groups_floats_, bottleneck_groups_floats(convs, h, wd));
      track(b.a, h, wd);
      track(b.b, h, wd);
      track(b.c, b.out_h, b.out_w);
      a_floats_ = std::max(a_floats_, size_t(b.w_b) * h * wd);
      stage_ping = std::max(stage_ping, size_t(c_out) * b.out_h * b.out_w);
      h = b.out_h;
      wd = b.out_w;
      stages_[s].push_back(std::move(b));
    }
    chained_[s] = std::all_of(stages_[s].begin(), stages_[s].end(),
                              [](const Block& b) { return b.one_kernel && !b.by_rows; });
    size_t& ping_part = chained_[s] ? ping_groups : ping_rows;
    ping_part = std::max(ping_part, stage_ping);
    c_in = c_out;
    level_c_[s + 1] = c_out;
    level_h_[s + 1] = h;
    level_w_[s + 1] = wd;
  }
  // The scratch: the single convs' part, then the band buffers, then the group buffers (one
  // region for all stages: separate ones per stage were slower, a larger footprint), disjoint.
  // A core that writes lines another core wrote last waits for them, so each thread's band
  // buffer stays where it is in every block, and an unused slot lies between two threads'
  // buffers: with the buffers side by side, thread 1's share of stage 1 took 320 µs against
  // thread 0's 235 (BM_RegNetTrunk/2; 64 KiB apart 272, a slot apart 238-247 µs).
  band_off_ = (scratch_ + 15) / 16 * 16;
  groups_off_ = band_off_ + kBandThreads * band_stride();
  scratch_ = groups_off_ + groups_floats_;
  // The same for the block outputs: the stages by rows and those by groups (each thread on
  // its channels) have their own part of `ping`. A run on one thread keeps the old, smaller
  // footprint (bands_at(), groups_at(), block_out()): no other core to keep lines from.
  ping_off_ = (ping_rows + 15) / 16 * 16;
  ping_floats_ = ping_off_ + ping_groups;
}

void RegNetX400MF::plan(Work& work) const {
  work.a.resize({int64_t(a_floats_)});
  work.stacked.resize({int64_t(stacked_floats_)});
  work.ping.resize({int64_t(ping_floats_)});
  // Touched now, so the first run does not pay the page faults.
  work.a.fill(0.f);
  work.stacked.fill(0.f);
  work.ping.fill(0.f);
}

void RegNetX400MF::run_block(const Block& blk, ConstCHW x, CHW out, Work& work, float* scratch,
                             int threads) const {
  if (blk.one_kernel) {
    const BottleneckConvs convs = convs_of(blk.a, blk.b, blk.c, blk.proj);
    if (blk.by_rows)
      bottleneck_rows(convs, x, out, scratch + bands_at(threads), kBandThreads * band_stride(), threads,
                      band_stride());
    else
      bottleneck_groups(convs, x, out, scratch + groups_at(threads), groups_floats_, threads);
    return;
  }
  CHW a{work.a.data(), blk.w_b, blk.in_h, blk.in_w};
  blk.a.run(x, a, scratch, threads);
  CHW fb{work.stacked.data(), blk.w_b, blk.out_h, blk.out_w};
  blk.b.run(a, fb, scratch, threads);
  if (blk.proj) {
    CHW xs{fb.data + fb.numel(), blk.c_in, blk.out_h, blk.out_w};
    subsample(x, blk.stride, xs, threads);
    CHW stacked{fb.data, blk.w_b + blk.c_in, blk.out_h, blk.out_w};
    blk.c.run(stacked, out, scratch, threads);
  } else {
    blk.c.run_residual(fb, x, out, threads);
  }
}

void RegNetX400MF::run(ConstCHW rgb, const std::array<CHW, kLevels>& out, Work& work,
                       float* scratch, int threads, std::vector<StageTime>* stage_times) const {
  check_chw(rgb, 3, in_h_, in_w_, "RegNetX400MF", "input");
  for (int l = 0; l < kLevels; ++l)
    check_chw(out[l], level_c_[l], level_h_[l], level_w_[l], "RegNetX400MF", "output");
  if (work.a.numel() < int64_t(a_floats_) || work.stacked.numel() < int64_t(stacked_floats_) ||
      work.ping.numel() < int64_t(ping_floats_))
    throw std::logic_error("RegNetX400MF::run: work not planned");

  StageTimer timer(stage_times);
  {
    auto t = timer.scope("stem", level_flops_[0] * 1e-9);
    stem_.run(rgb, out[0], scratch, threads);
  }
  for (int s = 0; s < int(stages_.size()); ++s) {
    auto t = timer.scope("stage" + std::to_string(s + 1), level_flops_[s + 1] * 1e-9);
    const auto& blocks = stages_[s];
    const int n = int(blocks.size());
    if (chained_[s]) {
      BottleneckStep steps[kMaxDepth];
      for (int i = 0; i < n; ++i) {
        const Block& b = blocks[i];
        steps[i] = BottleneckStep{convs_of(b.a, b.b, b.c, b.proj), i ? ConstCHW(steps[i - 1].out) : out[s],
                                  block_out(s, i, out, work, threads)};
      }
      bottleneck_groups_chain(steps, n, scratch + groups_at(threads), groups_floats_, threads);
      continue;
    }
    ConstCHW x = out[s];
    for (int i = 0; i < n; ++i) {
      const CHW dst = block_out(s, i, out, work, threads);
      run_block(blocks[i], x, dst, work, scratch, threads);
      x = dst;
    }
  }
}

CHW RegNetX400MF::block_out(int s, int i, const std::array<CHW, kLevels>& out, Work& work,
                            int threads) const {
  const Block& b = stages_[s][i];
  if ((int(stages_[s].size()) - 1 - i) % 2 == 0) return out[s + 1];
  const size_t part = threads > 1 && chained_[s] ? ping_off_ : 0;  // the stages by groups' part
  return CHW{work.ping.data() + part, b.c_out, b.out_h, b.out_w};
}

}  // namespace mmism
