// mmism.point_ops: the C++ PointNet++ point ops (docs/model.md §8.5) on numpy arrays, with the
// argument order and results of tools/mmism_ref/point_ops.py, so the trainer can compute (and
// cache) the deployed indices in-process. Each takes an optional leading batch dimension and
// releases the GIL while it computes.
#include <pybind11/numpy.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tools/python/src/arrays.h"
#include "src/kernels/ball_query.h"
#include "src/kernels/fps.h"
#include "src/kernels/fps_grid.h"
#include "src/kernels/three_nn.h"
#include "tools/python/src/bindings.h"

namespace mmism::py_binding {

namespace {

using F32 = py::array_t<float, py::array::c_style>;
using I64 = py::array_t<int64_t>;

// From this many points on FpsGrid beats the full scan (the SA layer's own choice).
constexpr int kFpsGridMinPoints = 512;

struct Cloud {
  F32 a;
  bool batched = false;
  int B = 1, n = 0;
  const float* batch(int b) const { return a.data() + int64_t(b) * n * 3; }
};

Cloud cloud(const py::handle& obj, const std::string& what) {
  Cloud c;
  c.a = checked_batch<float>(obj, what, {-1, 3});
  c.batched = c.a.ndim() == 3;
  const py::ssize_t n = c.a.shape(c.a.ndim() - 2);
  if (n > std::numeric_limits<int32_t>::max()) throw Error(what + ": more than 2^31 - 1 points");
  c.n = int(n);
  c.B = c.batched ? int(c.a.shape(0)) : 1;
  const float* p = c.a.data();
  for (int64_t i = 0, end = int64_t(c.B) * c.n * 3; i < end; ++i)
    if (!std::isfinite(p[i]))
      throw Error(what + ": point " + std::to_string(i / 3 % std::max(c.n, 1)) +
                  (c.batched ? " of batch " + std::to_string(i / 3 / std::max(c.n, 1)) : "") +
                  " is not finite");
  return c;
}

void same_batch(const Cloud& a, const Cloud& b, const std::string& what) {
  if (a.batched != b.batched || a.B != b.B)
    throw Error(what + ": both clouds need the same leading batch dimension (or none), got " +
                shape_str(a.a) + " and " + shape_str(b.a));
}

std::vector<py::ssize_t> out_shape(const Cloud& c, std::vector<py::ssize_t> rest) {
  if (c.batched) rest.insert(rest.begin(), c.B);
  return rest;
}

void widen(const std::vector<int32_t>& src, int64_t* dst) {
  for (size_t i = 0; i < src.size(); ++i) dst[i] = src[i];
}

I64 furthest_point_sample(const py::handle& xyz_obj, int npoint, int threads) {
  const std::string what = "furthest_point_sample";
  check_threads(threads, what);
  if (npoint < 0) throw Error(what + ": npoint must be >= 0, got " + std::to_string(npoint));
  const Cloud c = cloud(xyz_obj, what + " xyz");
  I64 out(out_shape(c, {npoint}));
  int64_t* o = out.mutable_data();
  std::fill(o, o + int64_t(c.B) * npoint, 0);
  if (npoint == 0 || c.n == 0) return out;  // all zeros, as the reference
  {
    py::gil_scoped_release unlocked;
    // Both give the same indices; the grid is single-threaded, the scan splits over threads.
    const bool use_grid = threads == 1 && c.n >= kFpsGridMinPoints;
    std::vector<int32_t> inds(npoint);
    std::vector<float> scratch(use_grid ? 0 : fps_scratch_floats(c.n, threads));
    FpsGrid grid;
    if (use_grid) grid.reserve(c.n);
    for (int b = 0; b < c.B; ++b) {
      if (use_grid)
        grid.run(c.batch(b), 3, c.n, npoint, inds.data());
      else
        mmism::furthest_point_sample(c.batch(b), 3, c.n, npoint, inds.data(), scratch.data(), threads);
      widen(inds, o + int64_t(b) * npoint);
    }
  }
  return out;
}

I64 ball_query(double radius, int nsample, const py::handle& xyz_obj, const py::handle& new_obj,
               int threads) {
  const std::string what = "ball_query";
  check_threads(threads, what);
  if (!std::isfinite(radius) || radius < 0)
    throw Error(what + ": radius must be finite and >= 0, got " + std::to_string(radius));
  if (nsample < 0) throw Error(what + ": nsample must be >= 0, got " + std::to_string(nsample));
  const Cloud xyz = cloud(xyz_obj, what + " xyz"), centres = cloud(new_obj, what + " new_xyz");
  same_batch(xyz, centres, what);
  const int m = centres.n;
  I64 out(out_shape(centres, {m, nsample}));
  int64_t* o = out.mutable_data();
  const int64_t per = int64_t(m) * nsample;
  std::fill(o, o + per * xyz.B, 0);
  const float r = float(radius);
  // No point can be closer than 0 (d2 < r2 = 0 never holds): all slots 0, as the reference.
  if (per == 0 || xyz.n == 0 || r * r == 0.f) return out;
  {
    py::gil_scoped_release unlocked;
    BallQueryGrid grid;
    grid.reserve(xyz.n, nsample, threads);
    std::vector<int32_t> idx(per);
    for (int b = 0; b < xyz.B; ++b) {
      grid.build(xyz.batch(b), 3, xyz.n, r);
      grid.query(centres.batch(b), 3, m, nsample, idx.data(), threads);
      widen(idx, o + b * per);
    }
  }
  return out;
}

py::tuple three_nn(const py::handle& unknown_obj, const py::handle& known_obj, int threads) {
  const std::string what = "three_nn";
  check_threads(threads, what);
  const Cloud unknown = cloud(unknown_obj, what + " unknown"), known = cloud(known_obj, what + " known");
  same_batch(unknown, known, what);
  const int n = unknown.n, m = known.n;
  py::array_t<float> dist(out_shape(unknown, {n, 3}));
  I64 idx(out_shape(unknown, {n, 3}));
  float* d = dist.mutable_data();
  int64_t* o = idx.mutable_data();
  {
    py::gil_scoped_release unlocked;
    std::vector<float> scratch(three_nn_scratch_floats(m));
    std::vector<int32_t> idx32(size_t(n) * 3);
    for (int b = 0; b < unknown.B; ++b) {
      mmism::three_nn(unknown.batch(b), 3, n, known.batch(b), 3, m, idx32.data(),
                      d + int64_t(b) * n * 3, scratch.data(), threads);
      widen(idx32, o + int64_t(b) * n * 3);
    }
  }
  return py::make_tuple(dist, idx);
}

}  // namespace

void bind_point_ops(py::module_& m) {
  py::module_ ops = m.def_submodule("point_ops", R"(PointNet++ point ops of the C++ library (docs/model.md §8.5).

Same arguments and results as tools/mmism_ref/point_ops.py, bit for bit: float32 distances
d2 = ((dx*dx + dy*dy) + dz*dz) without FMA, ties to the lowest index. Inputs are float32 numpy
arrays (N, 3) or batched (B, N, 3), finite; other dtypes raise mmism.Error (never a cast),
non-contiguous arrays are copied. Indices come back int64. The GIL is released while computing.)");
  ops.def("furthest_point_sample", &furthest_point_sample, py::arg("xyz"), py::arg("npoint"),
          py::kw_only(), py::arg("threads") = 1,
          R"(xyz float32 (N, 3) or (B, N, 3) -> int64 (npoint,) or (B, npoint) indices.

First index 0; each next one the point farthest from those taken (running minimum of d2, ties
-> lowest index); points with (x*x + y*y) + z*z <= 0.001 are never taken (unless all are).
N = 0 gives zeros.)");
  ops.def("ball_query", &ball_query, py::arg("radius"), py::arg("nsample"), py::arg("xyz"),
          py::arg("new_xyz"), py::kw_only(), py::arg("threads") = 1,
          R"(Points xyz float32 (N, 3), centres new_xyz (M, 3) (or both batched) -> int64 (M, nsample).

For each centre the first nsample points in index order with d2 < float32(radius)^2; the
first hit fills every slot, later hits overwrite slots 1, 2, ...; no hit -> all slots 0.)");
  ops.def("three_nn", &three_nn, py::arg("unknown"), py::arg("known"), py::kw_only(),
          py::arg("threads") = 1,
          R"(unknown float32 (n, 3), known (m, 3) (or both batched) -> (dist float32 (n, 3), idx int64 (n, 3)).

The three nearest known points in increasing d2 (earlier index wins ties), dist = sqrt(d2);
with fewer than three known points the missing slots get index 0 and dist inf.)");
}

}  // namespace mmism::py_binding
