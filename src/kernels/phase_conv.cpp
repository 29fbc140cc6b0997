// PhaseUpConv: the four phases as one 2x2 conv of 4d outputs, ordered 4 * o + ab so that an
// 8-channel pixel tile holds all four phases of two output channels, i.e. whole rows of the
// interleaved output (conv_impl::phase_interleave_elu_conv).
#include "src/kernels/phase_conv.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "src/kernels/conv2d_impl.h"

namespace mmism {
namespace {

std::string conv_name(int in_c, int d) {
  return "PhaseUpConv(" + std::to_string(in_c) + "->" + std::to_string(d) + ")";
}

Conv2d::Spec phase_spec(int in_c, int d) {
  Conv2d::Spec s;
  s.in_c = in_c;
  s.out_c = 4 * d;
  s.kh = s.kw = 2;
  return s;  // stride 1, no padding, no activation
}

}  // namespace

PhaseUpConv::PhaseUpConv(int in_c, int d, const std::vector<float>& weight, const std::vector<float>& bias)
    : in_c_(in_c), d_(d) {
  const std::string name = conv_name(in_c, d);
  if (in_c <= 0 || d <= 0 || d % 2 != 0)
    throw std::invalid_argument(name + ": need in_c > 0 and an even d > 0");
  const size_t per = size_t(in_c) * 4;  // one output channel's 2x2 weights
  if (weight.size() != size_t(4) * d * per || bias.size() != size_t(4) * d)
    throw std::invalid_argument(name + ": weight must have " + std::to_string(4 * d * per) +
                                " values and bias " + std::to_string(4 * d));
  std::vector<float> w(weight.size());
  bias_.resize(bias.size());
  for (int ab = 0; ab < 4; ++ab)
    for (int o = 0; o < d; ++o) {
      const size_t from = size_t(ab) * d + o, to = size_t(4) * o + ab;
      std::copy(weight.begin() + from * per, weight.begin() + (from + 1) * per, w.begin() + to * per);
      bias_[to] = bias[from];
    }
  packed_ = conv_impl::pack_blocked_weight(phase_spec(in_c, d), w);
}

size_t PhaseUpConv::scratch_floats(int h, int w) const {
  return conv_impl::blocked_scratch_floats(phase_spec(in_c_, d_), h + 2, w + 2, h + 1, w + 1);
}

double PhaseUpConv::flops(int h, int w) const {
  return 2.0 * 4 * d_ * in_c_ * 4 * double(h + 1) * (w + 1);
}

void PhaseUpConv::run(ConstCHW in, CHW out, float* scratch, int threads) const {
  // The messages are built only on error: run() allocates nothing.
  if (!in.data || !out.data) throw std::invalid_argument(conv_name(in_c_, d_) + ": null tensor view");
  if (in.c != in_c_ || in.h < 3 || in.w < 3)
    throw std::invalid_argument(conv_name(in_c_, d_) + ": input must be " + std::to_string(in_c_) + " x (h+2) x (w+2), h, w >= 1");
  if (out.c != d_ || out.h != 2 * (in.h - 2) || out.w != 2 * (in.w - 2))
    throw std::invalid_argument(conv_name(in_c_, d_) + ": output must be " + std::to_string(d_) + "x" +
                                std::to_string(2 * (in.h - 2)) + "x" + std::to_string(2 * (in.w - 2)));
  if (!scratch) throw std::invalid_argument(conv_name(in_c_, d_) + ": scratch required");
  conv_impl::phase_interleave_elu_conv(phase_spec(in_c_, d_), packed_.data(), bias_.data(), in, out,
                                       scratch, threads < 1 ? 1 : threads);
}

}  // namespace mmism
