// Conv2d path choice and dispatch, weight packing, the im2col paths and the plain direct
// kernel (the test oracle). Bias and activation are applied to each block right after it is
// computed, while it is still in cache.
#include "src/kernels/conv2d_impl.h"

#include <algorithm>
#include <cstring>

#include "src/kernels/act_packet.h"
#include "src/kernels/gemm.h"
#include "src/kernels/pointwise_kernel.h"
#include "src/runtime/parallel.h"

namespace mmism {
namespace conv_impl {
namespace {

inline int reflect_index(int i, int n) {  // ReflectionPad2d: edge not repeated
  if (i < 0) i = -i;
  if (i >= n) i = 2 * (n - 1) - i;
  return i;
}

// Output columns [lo, hi) whose input column ox*s + off lies inside [0, W).
inline void valid_cols(int off, int s, int W, int ow, int& lo, int& hi) {
  lo = off >= 0 ? 0 : (-off + s - 1) / s;
  hi = (W - 1 - off) < 0 ? 0 : (W - 1 - off) / s + 1;
  lo = std::min(lo, ow);
  hi = std::max(lo, std::min(hi, ow));
}

// dst[ox] = row[ox*s + off] for ox < ow, with the padding rule outside the row.
void gather_row(float* dst, const float* row, int off, int s, int W, int ow, bool reflect) {
  int lo, hi;
  valid_cols(off, s, W, ow, lo, hi);
  for (int ox = 0; ox < lo; ++ox) dst[ox] = reflect ? row[reflect_index(ox * s + off, W)] : 0.f;
  if (s == 1) {
    std::memcpy(dst + lo, row + lo + off, sizeof(float) * size_t(hi - lo));
  } else {
    for (int ox = lo; ox < hi; ++ox) dst[ox] = row[ox * s + off];
  }
  for (int ox = hi; ox < ow; ++ox) dst[ox] = reflect ? row[reflect_index(ox * s + off, W)] : 0.f;
}

// acc[ox] += w * row[ox*s + off] for ox < ow, with the padding rule outside the row.
void axpy_row(float* acc, const float* row, float w, int off, int s, int W, int ow, bool reflect) {
  int lo, hi;
  valid_cols(off, s, W, ow, lo, hi);
  if (reflect) {
    for (int ox = 0; ox < lo; ++ox) acc[ox] += w * row[reflect_index(ox * s + off, W)];
    for (int ox = hi; ox < ow; ++ox) acc[ox] += w * row[reflect_index(ox * s + off, W)];
  }
  if (s == 1) {
    const float* r = row + off;
    for (int ox = lo; ox < hi; ++ox) acc[ox] += w * r[ox];
  } else {
    for (int ox = lo; ox < hi; ++ox) acc[ox] += w * row[ox * s + off];
  }
}

inline void bias_act(float* x, int n, float b, Act act) { kern::bias_act_span(act, b, x, n); }

}  // namespace

// The im2col path of a strided 1x1 conv multiplies with the pointwise register kernel.
static bool uses_pointwise_gemm(const Conv2d::Spec& s) {
  return choose_path(s) == Path::Im2col && s.kh == 1 && s.kw == 1;
}

Path choose_path(const Conv2d::Spec& s) {
  if (s.kh == 1 && s.kw == 1 && s.stride == 1 && s.pad == 0) return Path::Pointwise;
  const bool depthwise = s.groups == s.in_c && s.groups == s.out_c && s.groups > 1;
  if (!blocked_supports(s)) return Path::Im2col;
  if (depthwise) return Path::Depthwise;
  // Strided 1x1 (projection shortcuts): a subsampling im2col, then the pointwise kernel.
  if (s.kh == 1 && s.kw == 1) return Path::Im2col;
  // Everything else with stride <= 2 runs direct on padded planes: no 9x im2col matrix, which
  // measured faster than im2col + Eigen for the grouped RegNet convs, the 3-channel stem and
  // the dense 3x3 convs of the heads (tools/bench/bench_kernels).
  return Path::Blocked;
}

std::vector<float> pack_weight(const Conv2d::Spec& s, const std::vector<float>& w) {
  const Path path = choose_path(s);
  if (path == Path::Blocked) return pack_blocked_weight(s, w);
  if (path == Path::Pointwise || uses_pointwise_gemm(s)) {
    const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G;
    const size_t per = pointwise::packed_floats(cout_g, cin_g);
    std::vector<float> p(per * G);
    for (int g = 0; g < G; ++g)
      pointwise::pack(w.data() + size_t(g) * cout_g * cin_g, cout_g, cin_g, p.data() + per * g);
    return p;
  }
  return w;  // the other paths read the torch layout [out_c][in_c/g][kh][kw]
}

size_t scratch_floats(const Conv2d::Spec& s, int in_h, int in_w, int out_h, int out_w) {
  const Path path = choose_path(s);
  if (path == Path::Blocked || path == Path::Depthwise)
    return blocked_scratch_floats(s, in_h, in_w, out_h, out_w);
  if (path != Path::Im2col) return 0;
  return im2col_scratch_floats(s, out_h, out_w);
}

void direct_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                 CHW out, int threads) {
  const int cin_g = s.in_c / s.groups, cout_g = s.out_c / s.groups;
  const int oh = out.h, ow = out.w, H = in.h, W = in.w;
  const bool reflect = s.pad_mode == PadMode::Reflect;
  kern::parallel_for(threads, s.out_c, [&](int64_t oc) {
    const int g = oc / cout_g;
    const float* wo = weight + size_t(oc) * cin_g * s.kh * s.kw;
    float* op = out.channel(oc);
    for (int oy = 0; oy < oh; ++oy) {
      float* acc = op + size_t(oy) * ow;
      for (int ox = 0; ox < ow; ++ox) acc[ox] = 0.f;
      for (int ci = 0; ci < cin_g; ++ci) {
        const float* ip = in.channel(g * cin_g + ci);
        for (int ky = 0; ky < s.kh; ++ky) {
          int iy = oy * s.stride - s.pad + ky * s.dilation;
          if (iy < 0 || iy >= H) {
            if (!reflect) continue;
            iy = reflect_index(iy, H);
          }
          const float* row = ip + size_t(iy) * W;
          for (int kx = 0; kx < s.kw; ++kx)
            axpy_row(acc, row, wo[(ci * s.kh + ky) * s.kw + kx], kx * s.dilation - s.pad, s.stride,
                     W, ow, reflect);
        }
      }
      bias_act(acc, ow, bias ? bias[oc] : 0.f, s.act);
    }
  });
}

namespace {

// im2col of output rows [r0, r1) of group g into col (the full (in_c*kh*kw) x N matrix).
void im2col_rows(const Conv2d::Spec& s, ConstCHW in, int oh, int ow, float* col, int g, int r0, int r1) {
  const int cin_g = s.in_c / s.groups, Kg = cin_g * s.kh * s.kw, N = oh * ow;
  const int H = in.h, W = in.w;
  const bool reflect = s.pad_mode == PadMode::Reflect;
  for (int ci = 0; ci < cin_g; ++ci) {
    const float* ip = in.channel(g * cin_g + ci);
    for (int ky = 0; ky < s.kh; ++ky)
      for (int kx = 0; kx < s.kw; ++kx) {
        const int k = g * Kg + (ci * s.kh + ky) * s.kw + kx;
        float* dst = col + size_t(k) * N;
        for (int oy = r0; oy < r1; ++oy) {
          float* d = dst + size_t(oy) * ow;
          int iy = oy * s.stride - s.pad + ky * s.dilation;
          if (iy < 0 || iy >= H) {
            if (!reflect) {
              std::fill(d, d + ow, 0.f);
              continue;
            }
            iy = reflect_index(iy, H);
          }
          gather_row(d, ip + size_t(iy) * W, kx * s.dilation - s.pad, s.stride, W, ow, reflect);
        }
      }
  }
}

// Strided 1x1: the im2col is a subsampling copy, then the pointwise kernel (packed weights).
void strided_pointwise_conv(const Conv2d::Spec& s, const float* packed, const float* bias,
                            ConstCHW in, CHW out, float* scratch, int threads) {
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G;
  const int oh = out.h, ow = out.w, N = oh * ow;
  kern::parallel(int64_t(s.in_c) * N >= kern::kParallelMinElems ? threads : 1, [&](int t, int nt) {
    for (int g = 0; g < G; ++g) im2col_rows(s, in, oh, ow, scratch, g, oh * t / nt, oh * (t + 1) / nt);
  });
  const size_t per = pointwise::packed_floats(cout_g, cin_g);
  for (int g = 0; g < G; ++g)
    pointwise::run(packed + per * g, bias + g * cout_g, cout_g, cin_g, scratch + size_t(g) * cin_g * N,
                   N, out.channel(g * cout_g), N, N, s.act, threads);
}

}  // namespace

size_t im2col_scratch_floats(const Conv2d::Spec& s, int out_h, int out_w) {
  return size_t(s.in_c) * s.kh * s.kw * size_t(std::max(out_h, 0)) * std::max(out_w, 0);
}

void im2col_gemm_conv(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in,
                      CHW out, float* scratch, int threads) {
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G;
  const int oh = out.h, ow = out.w;
  const int N = oh * ow, Kg = cin_g * s.kh * s.kw;
  auto gemm_block = [&](int g, int r0, int r1, int gemm_threads) {
    const int n0 = r0 * ow, nb = (r1 - r0) * ow;
    float* C = out.data + size_t(g) * cout_g * N + n0;
    gemm(cout_g, nb, Kg, weight + size_t(g) * cout_g * Kg, Kg, scratch + size_t(g) * Kg * N + n0, N, C,
         N, false, gemm_threads);
    for (int o = 0; o < cout_g; ++o) bias_act(C + size_t(o) * N, nb, bias ? bias[g * cout_g + o] : 0.f, s.act);
  };
  // Work items: (group, block of output rows). Row blocks give the threads independent
  // columns when there are fewer groups than threads.
  int row_blocks = 1;
  if (G < threads) {
    const int min_cols = 256;
    row_blocks = std::max(1, std::min(threads * 2 / G, N / min_cols));
    row_blocks = std::min(row_blocks, oh);
  }
  const int items = G * row_blocks;
  if (items < threads && G == 1) {  // small map: one GEMM, threads split inside it
    im2col_rows(s, in, oh, ow, scratch, 0, 0, oh);
    gemm_block(0, 0, oh, threads);
    return;
  }
  kern::parallel(threads, [&](int t, int nt) {
    for (int it = t; it < items; it += nt) {
      const int g = it / row_blocks, b = it % row_blocks;
      const int r0 = int(int64_t(oh) * b / row_blocks), r1 = int(int64_t(oh) * (b + 1) / row_blocks);
      if (r1 <= r0) continue;
      im2col_rows(s, in, oh, ow, scratch, g, r0, r1);
      gemm_block(g, r0, r1, 1);
    }
  });
}

// A tiny conv runs on the calling thread: the fork/join would cost more than it saves.
static int conv_threads(const Conv2d::Spec& s, CHW out, int threads) {
  const double flops = 2.0 * s.out_c * (s.in_c / s.groups) * s.kh * s.kw * double(out.h) * out.w;
  return flops < kern::kParallelMinFlops ? 1 : threads;
}

void run_pointwise(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in, CHW out,
                   int threads, const float* residual) {
  // register kernel straight on the input planes
  threads = conv_threads(s, out, threads);
  const int G = s.groups, cin_g = s.in_c / G, cout_g = s.out_c / G;
  const size_t per = pointwise::packed_floats(cout_g, cin_g);
  const int64_t n = in.plane();
  for (int g = 0; g < G; ++g)
    pointwise::run(weight + per * g, bias + g * cout_g, cout_g, cin_g, in.channel(g * cin_g), n,
                   out.channel(g * cout_g), n, n, s.act, threads,
                   residual ? residual + int64_t(g) * cout_g * n : nullptr, n);
}

void run(const Conv2d::Spec& s, const float* weight, const float* bias, ConstCHW in, CHW out,
         float* scratch, int threads) {
  threads = conv_threads(s, out, threads);
  switch (choose_path(s)) {
    case Path::Pointwise:
      run_pointwise(s, weight, bias, in, out, threads);
      return;
    case Path::Depthwise:
      depthwise_conv(s, weight, bias, in, out, scratch, threads);
      return;
    case Path::Blocked:
      blocked_conv(s, weight, bias, in, out, scratch, threads);
      return;
    case Path::Im2col:
      if (s.kh == 1 && s.kw == 1)
        strided_pointwise_conv(s, weight, bias, in, out, scratch, threads);
      else
        im2col_gemm_conv(s, weight, bias, in, out, scratch, threads);
      return;
  }
}

}  // namespace conv_impl
}  // namespace mmism
