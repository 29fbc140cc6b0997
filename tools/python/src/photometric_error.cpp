#include "tools/python/src/photometric_error.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "src/runtime/parallel.h"

namespace mmism::train {

namespace {

// The constants as torch applies Python floats to float32 maps: computed in double, rounded.
constexpr float kC1 = float(0.01 * 0.01);
constexpr float kC2 = float(0.03 * 0.03);
constexpr double kSsimWeight = 0.85;

// Index of padded position i (0 .. n+1) in an extent of n (reflection, n >= 2).
inline int reflect(int i, int n) { return i == 0 ? 1 : (i == n + 1 ? n - 2 : i - 1); }

// The window statistics of one output row: for padded columns j = 0 .. w+1 the vertical 3-sums
// of x, x², x·y (and y, y² for the target), then horizontal 3-sums / 9 for w outputs.
struct RowStats {
  std::vector<float> vx, vxx, vxy, vy, vyy;  // w + 2 each
  explicit RowStats(int w) : vx(w + 2), vxx(w + 2), vxy(w + 2), vy(w + 2), vyy(w + 2) {}

  // Rows r0, r1, r2 of planes X, Y (reflected row indices already applied).
  void vertical(const float* X, const float* Y, int w, const int r[3]) {
    const float *x0 = X + r[0] * w, *x1 = X + r[1] * w, *x2 = X + r[2] * w;
    const float *y0 = Y + r[0] * w, *y1 = Y + r[1] * w, *y2 = Y + r[2] * w;
    auto column = [&](int j, int col) {
      const float a = x0[col], b = x1[col], c = x2[col];
      const float p = y0[col], q = y1[col], s = y2[col];
      vx[j] = (a + b) + c;
      vxx[j] = (a * a + b * b) + c * c;
      vxy[j] = (a * p + b * q) + c * s;
      vy[j] = (p + q) + s;
      vyy[j] = (p * p + q * q) + s * s;
    };
    column(0, 1);
    for (int j = 1; j <= w; ++j) column(j, j - 1);
    column(w + 1, w - 2);
  }
};

inline float hsum9(const std::vector<float>& v, int i) { return ((v[i] + v[i + 1]) + v[i + 2]) / 9.0f; }

// The SSIM factors at one pixel, as photometric.ssim_parts.
struct Ssim {
  float mu_x, mu_y, a1, a2, b1, b2;
  Ssim(const RowStats& r, int i) {
    mu_x = hsum9(r.vx, i);
    mu_y = hsum9(r.vy, i);
    const float xx = hsum9(r.vxx, i), xy = hsum9(r.vxy, i), yy = hsum9(r.vyy, i);
    const float sigma_y = yy - mu_y * mu_y;
    a1 = 2.0f * mu_x * mu_y + kC1;
    a2 = 2.0f * (xy - mu_x * mu_y) + kC2;
    b1 = (mu_x * mu_x + mu_y * mu_y) + kC1;
    b2 = ((xx - mu_x * mu_x) + sigma_y) + kC2;
  }
};

inline void window_rows(int h, int H, int r[3]) {
  for (int k = 0; k < 3; ++k) r[k] = reflect(h + k, H);
}

template <class Body>
void per_image(const PhotometricShape& s, int threads, Body&& body) {
  kern::parallel_for_dynamic(threads, s.n, 1, [&](int64_t i, int) { body(i); });
}

}  // namespace

void photometric_error(const float* x, const float* y, const PhotometricShape& s, float* out,
                       int threads) {
  const int C = s.c, H = s.h, W = s.w;
  const int64_t plane = int64_t(H) * W;
  const float k_ssim = float(kSsimWeight), k_l1 = float(1 - kSsimWeight);
  per_image(s, threads, [&](int64_t n) {
    RowStats rows(W);
    std::vector<float> l1(plane, 0.0f);
    float* o = out + n * plane;
    std::fill(o, o + plane, 0.0f);
    for (int c = 0; c < C; ++c) {
      const float* X = x + (n * C + c) * plane;
      const float* Y = y + (int64_t(n % s.b) * C + c) * plane;
      for (int h = 0; h < H; ++h) {
        int r[3];
        window_rows(h, H, r);
        rows.vertical(X, Y, W, r);
        float* oh = o + int64_t(h) * W;
        float* lh = l1.data() + int64_t(h) * W;
        for (int i = 0; i < W; ++i) {
          const Ssim q(rows, i);
          const float d = std::min(std::max((1.0f - (q.a1 * q.a2) / (q.b1 * q.b2)) / 2.0f, 0.0f), 1.0f);
          oh[i] += d;
          lh[i] += std::fabs(Y[int64_t(h) * W + i] - X[int64_t(h) * W + i]);
        }
      }
    }
    for (int64_t p = 0; p < plane; ++p)
      o[p] = k_ssim * (o[p] / float(C)) + k_l1 * (l1[p] / float(C));
  });
}

void photometric_error_backward(const float* x, const float* y, const float* g,
                                const PhotometricShape& s, float* gx, int threads) {
  const int C = s.c, H = s.h, W = s.w;
  const int64_t plane = int64_t(H) * W;
  const int PW = W + 4;  // the window-gradient maps, zero-padded by 2 (their adjoint sums)
  const float k_s = float(-kSsimWeight / (2 * C)), k_l1 = float((1 - kSsimWeight) / C);
  per_image(s, threads, [&](int64_t n) {
    RowStats rows(W);
    std::vector<float> gmap(size_t(3) * (H + 4) * PW, 0.0f);  // d/d mu_x, d/d xx, d/d xy
    float* G[3] = {gmap.data(), gmap.data() + (H + 4) * PW, gmap.data() + 2 * (H + 4) * PW};
    std::vector<float> v(size_t(3) * PW), gxp(W + 2);
    const float* gn = g + n * plane;
    for (int c = 0; c < C; ++c) {
      const float* X = x + (n * C + c) * plane;
      const float* Y = y + (int64_t(n % s.b) * C + c) * plane;
      float* GX = gx + (n * C + c) * plane;
      // 1. the gradient of each window statistic at each output pixel
      for (int h = 0; h < H; ++h) {
        int r[3];
        window_rows(h, H, r);
        rows.vertical(X, Y, W, r);
        const int64_t at = int64_t(h + 2) * PW + 2;
        for (int i = 0; i < W; ++i) {
          const Ssim q(rows, i);
          const float num = q.a1 * q.a2, den = q.b1 * q.b2, sr = num / den, d = (1.0f - sr) / 2.0f;
          const float g_s = (gn[int64_t(h) * W + i] * k_s) * float(d >= 0.0f && d <= 1.0f);
          const float g_num = g_s / den, g_den = -g_s * sr / den;
          const float g_a1 = g_num * q.a2, g_a2 = g_num * q.a1;
          const float g_b1 = g_den * q.b2, g_b2 = g_den * q.b1;
          G[0][at + i] = 2.0f * q.mu_y * (g_a1 - g_a2) + 2.0f * q.mu_x * (g_b1 - g_b2);
          G[1][at + i] = g_b2;
          G[2][at + i] = 2.0f * g_a2;
        }
      }
      // 2. their adjoint 3x3 window sums at each padded pixel, back through the padding
      std::fill(GX, GX + plane, 0.0f);
      for (int i = 0; i < H + 2; ++i) {
        for (int k = 0; k < 3; ++k) {
          const float *a = G[k] + int64_t(i) * PW, *b = a + PW, *e = b + PW;
          float* vk = v.data() + k * PW;
          for (int j = 0; j < PW; ++j) vk[j] = (a[j] + b[j]) + e[j];
        }
        const int row = reflect(i, H);
        const float* xr = X + int64_t(row) * W;
        const float* yr = Y + int64_t(row) * W;
        for (int j = 0; j < W + 2; ++j) {
          const int col = reflect(j, W);
          const float t_mu = ((v[j] + v[j + 1]) + v[j + 2]) / 9.0f;
          const float t_xx = ((v[PW + j] + v[PW + j + 1]) + v[PW + j + 2]) / 9.0f;
          const float t_xy = ((v[2 * PW + j] + v[2 * PW + j + 1]) + v[2 * PW + j + 2]) / 9.0f;
          gxp[j] = (t_mu + 2.0f * xr[col] * t_xx) + yr[col] * t_xy;
        }
        float* gr = GX + int64_t(row) * W;
        gr[1] += gxp[0];
        for (int j = 1; j <= W; ++j) gr[j - 1] += gxp[j];
        gr[W - 2] += gxp[W + 1];
      }
      // 3. the L1 term
      for (int64_t p = 0; p < plane; ++p) {
        const float diff = X[p] - Y[p];
        GX[p] += (gn[p] * k_l1) * float((diff > 0.0f) - (diff < 0.0f));
      }
    }
  });
}

}  // namespace mmism::train
