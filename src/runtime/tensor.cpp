#include "src/runtime/tensor.h"

#include <cstdlib>
#include <cstring>
#include <new>
#include <sstream>
#include <stdexcept>

namespace mmism {

int64_t shape_numel(const Shape& s) {
  int64_t n = 1;
  for (int64_t d : s) {
    if (d < 0) throw std::invalid_argument("negative dimension in shape " + shape_str(s));
    n *= d;
  }
  return n;
}

std::string shape_str(const Shape& s) {
  std::ostringstream o;
  o << '[';
  for (size_t i = 0; i < s.size(); ++i) o << (i ? ", " : "") << s[i];
  o << ']';
  return o.str();
}

float* aligned_alloc_floats(size_t n) {
  if (n == 0) return nullptr;
  size_t bytes = ((n * sizeof(float) + 63) / 64) * 64;
  void* p = std::aligned_alloc(64, bytes);
  if (!p) throw std::bad_alloc();
  return static_cast<float*>(p);
}
void aligned_free_floats(float* p) { std::free(p); }
void Tensor::Free::operator()(float* p) const { aligned_free_floats(p); }

Tensor::Tensor(Shape shape) { resize(shape); }

Tensor::Tensor(const Tensor& o) {
  resize(o.shape_);
  if (numel_) std::memcpy(data(), o.data(), numel_ * sizeof(float));
}

Tensor& Tensor::operator=(const Tensor& o) {
  if (this != &o) {
    resize(o.shape_);
    if (numel_) std::memcpy(data(), o.data(), numel_ * sizeof(float));
  }
  return *this;
}

void Tensor::resize(const Shape& shape) {
  int64_t n = shape_numel(shape);
  if (static_cast<size_t>(n) > capacity_) {
    data_.reset(aligned_alloc_floats(static_cast<size_t>(n)));
    capacity_ = static_cast<size_t>(n);
  }
  shape_ = shape;
  numel_ = n;
}

void Tensor::fill(float v) {
  float* p = data();
  for (int64_t i = 0; i < numel_; ++i) p[i] = v;
}

int64_t Tensor::dim(int i) const {
  int n = ndim();
  int j = i < 0 ? n + i : i;
  if (j < 0 || j >= n)
    throw std::out_of_range("tensor dim " + std::to_string(i) + " of shape " + shape_str(shape_));
  return shape_[j];
}

namespace {
void chw_dims(const Shape& s, int& c, int& h, int& w) {
  if (s.size() == 4 && s[0] == 1) { c = int(s[1]); h = int(s[2]); w = int(s[3]); return; }
  if (s.size() == 3) { c = int(s[0]); h = int(s[1]); w = int(s[2]); return; }
  if (s.size() == 2) { c = int(s[0]); h = 1; w = int(s[1]); return; }
  if (s.size() == 1) { c = int(s[0]); h = 1; w = 1; return; }
  throw std::invalid_argument("tensor of shape " + shape_str(s) + " is not a CHW activation");
}
}  // namespace

CHW as_chw(Tensor& t) {
  CHW v; v.data = t.data(); chw_dims(t.shape(), v.c, v.h, v.w); return v;
}
ConstCHW as_chw(const Tensor& t) {
  ConstCHW v; v.data = t.data(); chw_dims(t.shape(), v.c, v.h, v.w); return v;
}

}  // namespace mmism
