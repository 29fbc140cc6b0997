// Which blocks the bottleneck kernels take, see bottleneck.h.
#include "src/kernels/bottleneck.h"

#include <stdexcept>
#include <string>

#include "src/kernels/act_packet.h"
#include "src/kernels/conv2d_impl.h"

namespace mmism {
namespace {

bool pointwise_1x1(const Conv2d::Spec& s) {
  return conv_impl::choose_path(s) == conv_impl::Path::Pointwise && s.groups == 1;
}

std::string shape(int c, int h, int w) {
  return std::to_string(c) + "x" + std::to_string(h) + "x" + std::to_string(w);
}

}  // namespace

bool bottleneck_supports(const BottleneckConvs& blk, int in_h, int in_w) {
  // Both 1x1s see at least one packet of columns: no scalar tail, which rounds otherwise.
  if (!blk.a || !blk.b || !blk.c || in_h < 1 || int64_t(in_h) * in_w < kern::kPacket) return false;
  const Conv2d::Spec &a = blk.a->spec(), &b = blk.b->spec(), &c = blk.c->spec();
  const int oh = blk.b->out_h(in_h), ow = blk.b->out_w(in_w);
  const bool shapes = b.in_c == a.out_c && b.out_c == a.out_c &&
                      c.in_c == b.out_c + (blk.proj ? a.in_c : 0) &&
                      (blk.proj || (b.stride == 1 && c.out_c == a.in_c));
  return shapes && pointwise_1x1(a) && pointwise_1x1(c) && b.kh == 3 && b.kw == 3 && b.pad == 1 &&
         b.dilation == 1 && b.pad_mode == PadMode::Zero && (b.stride == 1 || b.stride == 2) &&
         oh >= 1 && int64_t(oh) * ow >= kern::kPacket && conv_impl::choose_path(b) == conv_impl::Path::Blocked &&
         conv_impl::channel_tile_preferred(b, oh, ow);
}

void bottleneck_check(const BottleneckConvs& blk, ConstCHW x, CHW out, const char* who) {
  if (!bottleneck_supports(blk, x.h, x.w))
    throw std::invalid_argument(std::string(who) + ": block not supported on a " + shape(x.c, x.h, x.w) + " input");
  const int oh = blk.b->out_h(x.h), ow = blk.b->out_w(x.w), out_c = blk.c->spec().out_c;
  if (x.c != blk.a->spec().in_c || out.c != out_c || out.h != oh || out.w != ow || !x.data || !out.data)
    throw std::invalid_argument(std::string(who) + ": input " + shape(x.c, x.h, x.w) + " or output " +
                                shape(out.c, out.h, out.w) + " does not fit the block");
}

BottleneckDims::BottleneckDims(const BottleneckConvs& blk, int in_h, int in_w)
    : H(in_h),
      W(in_w),
      oh(blk.b->out_h(in_h)),
      ow(blk.b->out_w(in_w)),
      wb(blk.b->spec().in_c),
      cin(blk.a->spec().in_c),
      kc(blk.c->spec().in_c),
      wp(in_w + 2) {}

}  // namespace mmism
