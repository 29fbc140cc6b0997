// Max-pool, nearest/bilinear resize and bilinear grid sampling vs torch goldens.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "src/kernels/grid_sample.h"
#include "src/kernels/pool.h"
#include "src/kernels/resize.h"
#include "tests/kernels/golden_util.h"

namespace mmism {
namespace {
using namespace kernel_test;

void check_pool(const std::string& name, int k, int s, int p) {
  SCOPED_TRACE(name);
  const Tensor in = golden("pool_" + name + "_in"), ref = golden("pool_" + name + "_out");
  const ConstCHW v = as_chw(in);
  ASSERT_EQ(pool_out_size(v.h, k, s, p), ref.dim(-2));
  ASSERT_EQ(pool_out_size(v.w, k, s, p), ref.dim(-1));
  for (int threads : {1, 2}) {
    Tensor out = nan_tensor({v.c, ref.dim(-2), ref.dim(-1)});
    max_pool2d(v, as_chw(out), k, s, p, threads);
    EXPECT_TRUE(close_to(ref, out.data(), 0.0)) << "threads " << threads;  // max is exact
  }
}

TEST(KernelsPool, MaxPoolPaddingNeverWins) {
  check_pool("neg_odd", 3, 2, 1);
  check_pool("neg_even", 3, 2, 1);
  check_pool("neg_big", 3, 2, 1);
  check_pool("k2", 2, 2, 0);
  check_pool("k3s1", 3, 1, 1);
}

// The plain 2D loop of torch's upsample_bilinear2d (align_corners false), per output pixel: the
// separable kernel must give exactly these values (same products and sums in the same order).
Tensor plain_bilinear(const Tensor& in, int oh, int ow) {
  const int C = int(in.dim(0)), H = int(in.dim(1)), W = int(in.dim(2));
  auto tap = [](int d, int n_in, int n_out, int* i0, int* i1, float* l1) {
    float src = float(n_in) / float(n_out) * (float(d) + 0.5f) - 0.5f;
    if (src < 0.f) src = 0.f;
    *i0 = std::min(int(src), n_in - 1);
    *i1 = *i0 + (*i0 < n_in - 1 ? 1 : 0);
    *l1 = std::max(src - float(*i0), 0.f);
  };
  Tensor out({C, oh, ow});
  for (int c = 0; c < C; ++c)
    for (int y = 0; y < oh; ++y)
      for (int x = 0; x < ow; ++x) {
        int y0, y1, x0, x1;
        float hy, hx;
        tap(y, H, oh, &y0, &y1, &hy);
        tap(x, W, ow, &x0, &x1, &hx);
        const float* p = in.data() + int64_t(c) * H * W;
        const float t0 = (1.f - hx) * p[y0 * W + x0] + hx * p[y0 * W + x1];
        const float t1 = (1.f - hx) * p[y1 * W + x0] + hx * p[y1 * W + x1];
        out[(int64_t(c) * oh + y) * ow + x] = (1.f - hy) * t0 + hy * t1;
      }
  return out;
}

struct ResizeCase {
  int ih, iw, oh, ow;
};
std::vector<ResizeCase> resize_cases() {
  std::ifstream f(std::string(MMISM_GOLDEN_DIR) + "/kernels/resize_cases.txt");
  std::vector<ResizeCase> v;
  ResizeCase c;
  while (f >> c.ih >> c.iw >> c.oh >> c.ow) v.push_back(c);
  return v;
}

TEST(KernelsResize, NearestAndBilinear) {
  const auto cases = resize_cases();
  ASSERT_GE(cases.size(), 6u);
  for (size_t i = 0; i < cases.size(); ++i) {
    const ResizeCase& c = cases[i];
    const std::string id = std::to_string(i);
    SCOPED_TRACE("case " + id + ": " + std::to_string(c.ih) + "x" + std::to_string(c.iw) + " -> " +
                 std::to_string(c.oh) + "x" + std::to_string(c.ow));
    const Tensor in = golden("nearest" + id + "_in");
    const int C = int(in.dim(0));
    for (int threads : {1, 2}) {
      SCOPED_TRACE("threads " + std::to_string(threads));
      Tensor out = nan_tensor({C, c.oh, c.ow});
      resize_nearest(as_chw(in), as_chw(out), threads);
      EXPECT_TRUE(close_to(golden("nearest" + id + "_out"), out.data(), 0.0)) << "nearest";
      for (int ac : {0, 1}) {
        Tensor o = nan_tensor({C, c.oh, c.ow});
        resize_bilinear(as_chw(in), as_chw(o), ac == 1, threads);
        EXPECT_TRUE(close_to(golden("bilinear" + id + "_ac" + std::to_string(ac) + "_out"), o.data()))
            << "bilinear align_corners " << ac;
        if (ac == 0) {
          EXPECT_TRUE(close_to(plain_bilinear(in, c.oh, c.ow), o.data(), 0.0)) << "plain loop";
        }
      }
      Tensor acc = golden("addbilinear" + id + "_base");
      add_resize_bilinear(as_chw(in), as_chw(acc), threads);
      EXPECT_TRUE(close_to(golden("addbilinear" + id + "_out"), acc.data())) << "add_resize_bilinear";
    }
  }
}

TEST(KernelsResize, BilinearToOnePixel) {
  const Tensor in = golden("bilinear_one_in");
  for (int ac : {0, 1}) {
    Tensor o = nan_tensor({in.dim(0), 1, 1});
    resize_bilinear(as_chw(in), as_chw(o), ac == 1, 1);
    EXPECT_TRUE(close_to(golden("bilinear_one_ac" + std::to_string(ac) + "_out"), o.data()))
        << "align_corners " << ac;
  }
}

TEST(KernelsGridSample, BilinearBorderMatchesTorch) {
  const Tensor in = golden("grid_in"), ref = golden("grid_out");
  const std::vector<float> x = golden_vec("grid_x"), y = golden_vec("grid_y");
  const int n = int(x.size());
  ASSERT_EQ(ref.numel(), in.dim(0) * n);
  for (int threads : {1, 2}) {
    std::vector<float> out(size_t(ref.numel()), std::numeric_limits<float>::quiet_NaN());
    grid_sample_bilinear_border(as_chw(in), x.data(), y.data(), n, out.data(), threads);
    EXPECT_TRUE(close_to(ref, out.data())) << "threads " << threads;
  }
}

}  // namespace
}  // namespace mmism
