// mmism.train_ops: the trainer's fused photometric error (photometric_error.h) on float32
// arrays, writing into caller-provided outputs (torch tensors viewed as numpy), so the trainer's
// own allocator keeps the memory. Releases the GIL while it computes.
#include <pybind11/numpy.h>

#include <string>

#include "tools/python/src/arrays.h"
#include "tools/python/src/bindings.h"
#include "tools/python/src/photometric_error.h"

namespace mmism::py_binding {

namespace {

using F32 = py::array_t<float, py::array::c_style>;

struct Images {
  F32 x, y;
  train::PhotometricShape s;
};

Images images(const py::handle& x_obj, const py::handle& y_obj, const std::string& what) {
  Images im;
  im.x = checked_array<float>(x_obj, what + " x", {-1, -1, -1, -1});
  im.y = checked_array<float>(y_obj, what + " y", {-1, -1, -1, -1});
  const auto& x = im.x;
  const auto& y = im.y;
  if (x.shape(1) != y.shape(1) || x.shape(2) != y.shape(2) || x.shape(3) != y.shape(3))
    throw Error(what + ": images " + shape_str(x) + " and targets " + shape_str(y) +
                " differ in (C, H, W)");
  if (y.shape(0) < 1 || x.shape(0) % y.shape(0) != 0)
    throw Error(what + ": " + std::to_string(x.shape(0)) + " images are not a multiple of " +
                std::to_string(y.shape(0)) + " targets");
  if (x.shape(2) < 2 || x.shape(3) < 2)
    throw Error(what + ": images need at least 2 x 2 pixels for reflection padding, got " + shape_str(x));
  im.s.n = x.shape(0);
  im.s.b = int(y.shape(0));
  im.s.c = int(x.shape(1));
  im.s.h = int(x.shape(2));
  im.s.w = int(x.shape(3));
  return im;
}

void photometric_error(const py::handle& x, const py::handle& y, const py::handle& out_obj, int threads) {
  const std::string what = "photometric_error";
  check_threads(threads, what);
  const Images im = images(x, y, what);
  py::array out = writable_float_array(out_obj, what + " out", {im.s.n, 1, im.s.h, im.s.w});
  float* o = static_cast<float*>(out.mutable_data());
  py::gil_scoped_release unlocked;
  train::photometric_error(im.x.data(), im.y.data(), im.s, o, threads);
}

void photometric_error_backward(const py::handle& x, const py::handle& y, const py::handle& g_obj,
                                const py::handle& gx_obj, int threads) {
  const std::string what = "photometric_error_backward";
  check_threads(threads, what);
  const Images im = images(x, y, what);
  const F32 g = checked_array<float>(g_obj, what + " g", {im.s.n, 1, im.s.h, im.s.w});
  py::array gx = writable_float_array(gx_obj, what + " gx", {im.s.n, im.s.c, im.s.h, im.s.w});
  float* o = static_cast<float*>(gx.mutable_data());
  py::gil_scoped_release unlocked;
  train::photometric_error_backward(im.x.data(), im.y.data(), g.data(), im.s, o, threads);
}

}  // namespace

void bind_train_ops(py::module_& m) {
  auto t = m.def_submodule("train_ops", "The trainer's fused losses (tools/mmism_train)");
  t.def("photometric_error", &photometric_error, py::arg("x"), py::arg("y"), py::arg("out"),
        py::arg("threads") = 1,
        "Monodepth2's per-pixel photometric error 0.85*(1-SSIM)/2 + 0.15*|y-x| (channel means) of "
        "images x (N, C, H, W) against targets y (B, C, H, W), image i with target i % B, written "
        "into out (N, 1, H, W). float32, C order.");
  t.def("photometric_error_backward", &photometric_error_backward, py::arg("x"), py::arg("y"),
        py::arg("g"), py::arg("gx"), py::arg("threads") = 1,
        "The gradient of sum(g * photometric_error(x, y)) with respect to x, written into gx "
        "(N, C, H, W); g is (N, 1, H, W).");
}

}  // namespace mmism::py_binding
