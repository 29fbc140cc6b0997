#include "tools/python/src/arrays.h"

#include <cstdint>

namespace mmism::py_binding {

std::string shape_str(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

namespace {

std::string want_str(const std::vector<py::ssize_t>& want, bool batch) {
  std::string s = batch ? "([B,] " : "(";
  for (size_t i = 0; i < want.size(); ++i)
    s += (i ? ", " : "") + (want[i] < 0 ? std::string(i == 0 ? "N" : "*") : std::to_string(want[i]));
  return s + (want.size() == 1 ? ",)" : ")");
}

template <typename T>
py::array_t<T, py::array::c_style> checked(const py::handle& obj, const std::string& what,
                                           const std::vector<py::ssize_t>& want, bool batch) {
  const std::string dtype_name = py::str(py::dtype::of<T>());
  const std::string expected = dtype_name + " " + want_str(want, batch);
  if (obj.is_none()) throw Error(what + ": expected a " + expected + " array, got None");
  // numpy arrays pass through, torch tensors are viewed, lists converted; null if impossible.
  py::array a = py::array::ensure(obj);
  if (!a) throw Error(what + ": expected a " + expected + " array, got " +
                      std::string(py::str(py::type::handle_of(obj).attr("__name__"))));
  const std::string got = std::string(py::str(a.dtype())) + " " + shape_str(a);
  if (!py::isinstance<py::array_t<T>>(a))
    throw Error(what + ": expected a " + expected + " array, got " + got +
                " (convert with .astype(np." + dtype_name + "))");
  const py::ssize_t lead = a.ndim() - py::ssize_t(want.size());
  bool ok = lead == 0 || (batch && lead == 1);
  for (size_t i = 0; ok && i < want.size(); ++i)
    ok = want[i] < 0 || a.shape(lead + py::ssize_t(i)) == want[i];
  if (!ok) throw Error(what + ": expected a " + expected + " array, got " + got);
  // Contiguous input is returned as is; a strided view is copied into C order.
  auto c = py::array_t<T, py::array::c_style>::ensure(a);
  if (!c) throw Error(what + ": cannot make a C-contiguous copy of the " + got + " array");
  return c;
}

}  // namespace

py::array writable_float_array(const py::handle& obj, const std::string& what,
                               const std::vector<py::ssize_t>& shape) {
  py::array a = py::array::ensure(obj);
  bool ok = a && py::isinstance<py::array_t<float>>(a) && a.ndim() == py::ssize_t(shape.size()) &&
            (a.flags() & py::array::c_style) && a.writeable();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = a.shape(py::ssize_t(i)) == shape[i];
  if (!ok)
    throw Error(what + ": expected a writable C-contiguous float32 " + want_str(shape, false) + " array, got " +
                (a ? std::string(py::str(a.dtype())) + " " + shape_str(a) : std::string("no array")));
  return a;
}

int check_threads(int threads, const std::string& what) {
  if (threads < 1) throw Error(what + ": threads must be >= 1, got " + std::to_string(threads));
  return threads;
}

template <typename T>
py::array_t<T, py::array::c_style> checked_array(const py::handle& obj, const std::string& what,
                                                 const std::vector<py::ssize_t>& want) {
  return checked<T>(obj, what, want, false);
}

template <typename T>
py::array_t<T, py::array::c_style> checked_batch(const py::handle& obj, const std::string& what,
                                                 const std::vector<py::ssize_t>& want) {
  return checked<T>(obj, what, want, true);
}

template py::array_t<uint8_t, py::array::c_style> checked_array<uint8_t>(
    const py::handle&, const std::string&, const std::vector<py::ssize_t>&);
template py::array_t<float, py::array::c_style> checked_array<float>(
    const py::handle&, const std::string&, const std::vector<py::ssize_t>&);
template py::array_t<double, py::array::c_style> checked_array<double>(
    const py::handle&, const std::string&, const std::vector<py::ssize_t>&);
template py::array_t<float, py::array::c_style> checked_batch<float>(
    const py::handle&, const std::string&, const std::vector<py::ssize_t>&);

}  // namespace mmism::py_binding
