// Internal kernels behind Conv2d (not a contract for other areas): path choice, weight packing,
// scratch sizing and the run dispatch. Paths are chosen from the spec alone so the weight can
// be packed once at construction.
#pragma once
#include <cstddef>
#include <vector>

#include "src/kernels/conv2d.h"

namespace mmism {
namespace conv_impl {

enum class Path {
  Pointwise,  // 1x1, stride 1, no padding: GEMM straight on the input planes
  Depthwise,  // groups == in_c == out_c: per-channel kernel on padded planes
  Blocked,    // other convs with stride <= 2 and kh*kw <= 4096: direct register-tiled kernel
              // on padded, stride-phase-split input planes
  Im2col,     // the rest: strided 1x1 (subsample + pointwise kernel), or im2col + Eigen GEMM
};

Path choose_path(const Conv2d::Spec& s);
std::vector<float> pack_weight(const Conv2d::Spec& s, const std::vector<float>& torch_layout);
size_t scratch_floats(const Conv2d::Spec& s, int in_h, int in_w, int out_h, int out_w);
// in/out already validated by Conv2d::run.
void run(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in, CHW out,
         float* scratch, int threads);

// The Pointwise path, optionally with a residual (out's shape) added before the activation.
void run_pointwise(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in,
                   CHW out, int threads, const float* residual = nullptr);

// Straightforward direct convolution for any spec (torch weight layout); used by the depthwise
// path and as a cross-check in tests.
void direct_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                 CHW out, int threads);

// im2col + Eigen GEMM for any spec, torch weight layout (the Im2col path of non-1x1 convs).
size_t im2col_scratch_floats(const Conv2d::Spec& s, int out_h, int out_w);
void im2col_gemm_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                      CHW out, float* scratch, int threads);

// Blocked direct kernel (conv2d_blocked.cpp), register-tile schemes on the same planes:
// pixel tiles (8 output channels x up to 48 flat pixels), for groups whose width is a multiple
// of the SIMD width channel tiles (one packet of output channels x 3x8 pixels), the faster one
// on small maps, and for dense stride-1 convs whose output is a whole number of packets wide
// row tiles (pixel tiles of whole output rows, what Auto picks there; bit for bit the pixel
// tiles).
enum class BlockedScheme { Auto, PixelTiles, ChannelTiles, RowTiles };
bool blocked_supports(const Conv2d::Spec& s);
bool channel_tile_supports(const Conv2d::Spec& s);
bool channel_tile_preferred(const Conv2d::Spec& s, int out_h, int out_w);  // what Auto picks
std::vector<float> pack_blocked_weight(const Conv2d::Spec& s, const std::vector<float>& torch_layout);
size_t blocked_scratch_floats(const Conv2d::Spec& s, int in_h, int in_w, int out_h, int out_w);
// ChannelTiles and RowTiles fall back to PixelTiles when unsupported (or out_w < 8).
void blocked_conv(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in,
                  CHW out, float* scratch, int threads, BlockedScheme scheme = BlockedScheme::Auto);
// Channel tiles on the calling thread over `rows` output rows of groups [g0, g1) (out: output
// channel 0, planes of out_plane floats, rows of ow >= 8) from zero-padded planes the caller
// built: `planes` is the first input channel's padded row out_row * stride, rows of wp floats,
// channels ch_stride apart. Bit for bit the rows blocked_conv computes with
// BlockedScheme::ChannelTiles.
void channel_tile_rows(const Conv2d::Spec& s, const float* packed_weight, const float* bias,
                       const float* planes, int64_t wp, int64_t ch_stride, float* out, int64_t out_plane,
                       int rows, int ow, int g0, int g1);
// One output channel, 3x3, stride 1, no dilation (conv2d_one_channel.cpp): blocks of output
// rows from per-thread rings of padded input rows, one_channel_rows_floats() of scratch per
// thread; bit for bit the flat one-channel tiles of blocked_conv (BlockedScheme::PixelTiles).
bool one_channel_rows_supports(const Conv2d::Spec& s);
size_t one_channel_rows_floats(const Conv2d::Spec& s, int in_w);
void one_channel_rows_conv(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in,
                           CHW out, float* scratch, int threads);
// A dense conv's pixel tiles (row tiles where Auto takes them), each tile's output taken as slices of `slice` channels (slice a
// multiple of 8, at most kMaxTailSlice, s.out_c a multiple of it; groups 1) and slice i put
// through the 1x1 conv tails[i] (pointwise::pack layout, `slice` input channels) while it is in
// L1: the conv's own output map is never written. Bit for bit blocked_conv with pixel tiles into
// a map, then pointwise::run on each slice (the same FMAs in the same order). Scratch:
// blocked_scratch_floats().
struct PointwiseTail {
  const float* packed = nullptr;  // [out_c / 8 rounded up][slice][8]
  const float* bias = nullptr;    // out_c
  int out_c = 0;
  Act act = Act::None;
  CHW out;  // out_c x oh x ow, the conv's output size
};
constexpr int kMaxTailSlice = 64;
constexpr int kMaxTails = 16;
void pixel_tile_conv_tails(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in,
                           int slice, const PointwiseTail* tails, float* scratch, int threads);
// The pixel tiles' weights of 8-channel block ob of group grp in pack_blocked_weight()'s layout:
// 8 weights per (ci, tap) step, *wstep floats apart.
const float* pixel_tile_weights(const Conv2d::Spec& s, const float* packed_weight, int grp, int ob,
                                int64_t* wstep);
// The stem conv (conv2d_stem.cpp): groups 1, at most 4 input channels, 3x3, stride 2, zero pad
// 1, out_c % 8 == 0 and out_w >= one packet; by output rows from per-thread rings of 3 padded
// input rows split into even and odd columns, stem_rows_floats() of scratch per thread. Bit for
// bit the blocked path's tiles.
bool stem_rows_supports(const Conv2d::Spec& s, int out_w);
size_t stem_rows_floats(const Conv2d::Spec& s, int out_w);
void stem_rows_conv(const Conv2d::Spec& s, const float* packed_weight, const float* bias, ConstCHW in,
                    CHW out, float* scratch, int threads);
// Depthwise on the same padded planes (torch weight layout [c][kh][kw]); needs
// blocked_supports(s) and blocked_scratch_floats() of scratch.
void depthwise_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                    CHW out, float* scratch, int threads);

}  // namespace conv_impl
}  // namespace mmism
