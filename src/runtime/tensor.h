// Float32 tensors: an owning, 64-byte aligned Tensor and non-owning views over raw memory.
// Batch is always 1; activations are C x H x W, point sets C x N (H = 1) or N x C as named.
#pragma once
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

namespace mmism {

using Shape = std::vector<int64_t>;

int64_t shape_numel(const Shape& s);
std::string shape_str(const Shape& s);  // "[1, 3, 192, 256]"

// Owning float32 tensor. resize() reallocates only when the capacity is too small, so a
// buffer planned once is reused by every run without touching the allocator.
class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(Shape shape);
  Tensor(std::initializer_list<int64_t> shape) : Tensor(Shape(shape)) {}
  Tensor(const Tensor& other);
  Tensor& operator=(const Tensor& other);
  Tensor(Tensor&&) noexcept = default;
  Tensor& operator=(Tensor&&) noexcept = default;

  void resize(const Shape& shape);  // contents unspecified afterwards
  void fill(float v);

  float* data() { return data_.get(); }
  const float* data() const { return data_.get(); }
  const Shape& shape() const { return shape_; }
  int64_t numel() const { return numel_; }
  int ndim() const { return static_cast<int>(shape_.size()); }
  int64_t dim(int i) const;  // negative i counts from the end; throws on a bad index
  size_t capacity() const { return capacity_; }
  bool empty() const { return numel_ == 0; }

  float& operator[](int64_t i) { return data_.get()[i]; }
  float operator[](int64_t i) const { return data_.get()[i]; }

 private:
  struct Free { void operator()(float* p) const; };
  std::unique_ptr<float[], Free> data_;
  Shape shape_;
  int64_t numel_ = 0;
  size_t capacity_ = 0;
};

// Non-owning views of one C x H x W activation (batch 1).
struct CHW {
  float* data = nullptr;
  int c = 0, h = 0, w = 0;
  int64_t plane() const { return int64_t(h) * w; }
  int64_t numel() const { return int64_t(c) * h * w; }
  float* channel(int i) const { return data + i * plane(); }
};
struct ConstCHW {
  const float* data = nullptr;
  int c = 0, h = 0, w = 0;
  ConstCHW() = default;
  ConstCHW(const float* d, int c_, int h_, int w_) : data(d), c(c_), h(h_), w(w_) {}
  ConstCHW(const CHW& v) : data(v.data), c(v.c), h(v.h), w(v.w) {}  // NOLINT: implicit on purpose
  int64_t plane() const { return int64_t(h) * w; }
  int64_t numel() const { return int64_t(c) * h * w; }
  const float* channel(int i) const { return data + i * plane(); }
};

// View a tensor of shape [1,C,H,W], [C,H,W], [C,N] (H=1) or [N] as CHW; throws otherwise.
CHW as_chw(Tensor& t);
ConstCHW as_chw(const Tensor& t);

// Aligned scratch allocation for plan-time buffers.
float* aligned_alloc_floats(size_t n);
void aligned_free_floats(float* p);

}  // namespace mmism
