// Minimal .npy reader/writer (format 1.0/2.0, little-endian, C order) for golden tensors
// and `mmism dump`. Reads f4, f8, i4, i8, u1, b1; writes f4 and i4.
#pragma once
#include <string>
#include <vector>

#include "src/runtime/tensor.h"

namespace mmism {

struct NpyArray {
  Shape shape;
  std::string dtype;        // numpy descr, e.g. "<f4"
  std::vector<char> bytes;  // raw data, C order
  int64_t numel() const { return shape_numel(shape); }
  std::vector<float> to_float() const;
  std::vector<int64_t> to_int() const;
  Tensor to_tensor() const;
};

NpyArray read_npy(const std::string& path);  // throws std::runtime_error naming the file
Tensor read_npy_tensor(const std::string& path);
// Written atomically (temp file + rename).
void write_npy(const std::string& path, const float* data, const Shape& shape);
void write_npy(const std::string& path, const int32_t* data, const Shape& shape);
inline void write_npy(const std::string& path, const Tensor& t) { write_npy(path, t.data(), t.shape()); }

}  // namespace mmism
