// numpy <-> C++ helpers shared by the binding files: checked views of input arrays (exact
// dtype, shape, C order) and zero-copy outputs that own a moved std::vector.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <utility>
#include <vector>

#include <mmism/mmism.h>

namespace mmism::py_binding {

namespace py = pybind11;

// "(192, 256, 3)" for messages.
std::string shape_str(const py::array& a);

// `obj` as a C-contiguous array of exactly dtype T with shape `want` (-1 = any extent).
// Non-contiguous input (slices, transposes) is copied; any other dtype or shape throws
// mmism::Error "<what>: expected <dtype> <shape>, got ...". Never converts dtypes silently:
// a float image passed as rgb is an error, not a cast.
template <typename T>
py::array_t<T, py::array::c_style> checked_array(const py::handle& obj, const std::string& what,
                                                 const std::vector<py::ssize_t>& want);

// Same, but the number of dimensions may be want.size() or want.size() + 1 (a leading batch).
template <typename T>
py::array_t<T, py::array::c_style> checked_batch(const py::handle& obj, const std::string& what,
                                                 const std::vector<py::ssize_t>& want);

// `obj` as a writable C-contiguous float32 array of exactly `shape`, to be written in place
// (never a copy: the caller's buffer, e.g. a torch tensor's .numpy()). Anything else throws
// mmism::Error "<what>: expected a writable C-contiguous float32 <shape> array, got ...".
py::array writable_float_array(const py::handle& obj, const std::string& what,
                               const std::vector<py::ssize_t>& shape);

// `threads` if >= 1, else mmism::Error "<what>: threads must be >= 1, got ...".
int check_threads(int threads, const std::string& what);

// A numpy array that takes over `v` (no copy); the vector is freed with the array.
template <typename T>
py::array_t<T> to_numpy(std::vector<T>&& v, const std::vector<py::ssize_t>& shape) {
  auto* owned = new std::vector<T>(std::move(v));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owned->data(), free_when_done);
}

// The same for a small fixed array (copied).
template <typename T, size_t N>
py::array_t<T> to_numpy(const std::array<T, N>& a, const std::vector<py::ssize_t>& shape) {
  return to_numpy(std::vector<T>(a.begin(), a.end()), shape);
}

}  // namespace mmism::py_binding
