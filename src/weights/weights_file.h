// Reader for mmism weights files: safetensors (8-byte LE header length, JSON header, raw data)
// with "__metadata__": {"format": "mmism", "format_version": "1", "config": "<json>"}.
// See weights_format/SPEC.md. Every validation failure throws WeightsError naming the file,
// the tensor (when there is one) and the problem.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/runtime/tensor.h"

namespace mmism {

class WeightsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class DType { F32, F16, BF16 };
const char* dtype_name(DType d);

struct TensorEntry {
  std::string name;
  DType dtype = DType::F32;
  Shape shape;
  uint64_t begin = 0, end = 0;  // byte offsets into the data section
};

// Where a WeightsFile's bytes come from (weights_file.cpp): the open file, read range by range.
class WeightsSource;

class WeightsFile {
 public:
  static WeightsFile open(const std::string& path);
  // `name` is used in messages in place of a path.
  static WeightsFile from_memory(const void* data, size_t size, const std::string& name = "<memory>");

  const std::string& source() const { return source_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  const std::string& config_json() const;  // metadata "config"
  std::vector<std::string> names() const;  // sorted
  bool has(const std::string& name) const { return entries_.count(name) != 0; }
  bool has_prefix(const std::string& prefix) const;
  const TensorEntry& entry(const std::string& name) const;  // throws WeightsError if absent
  size_t tensor_count() const { return entries_.size(); }
  uint64_t file_size() const { return file_size_; }
  std::string checksum() const;  // FNV-1a 64 of the whole file, 16 hex digits

  // Converted to float32. Throws WeightsError when absent or the shape differs from `expect`.
  std::vector<float> floats(const std::string& name) const;
  std::vector<float> floats(const std::string& name, const Shape& expect) const;
  Tensor tensor(const std::string& name) const;
  // The tensor's stored bytes (entry(name).end - begin of them, in its own dtype), read now.
  std::vector<uint8_t> stored_bytes(const std::string& name) const;

  // floats() and tensor() record the tensors they read, in a record every copy of this file
  // shares. A model reads every tensor its layers use while it is built; then this throws a
  // WeightsError naming the tensors nothing read (a stray or misnamed tensor, or one of a task the
  // config does not list). The self-test vector (selftest.*) is read by `mmism verify`, not by a
  // layer, and is exempt.
  void check_all_used() const;
  // Counts `name` as used when the file has it: a tensor a layer knows and does not need (a
  // training-only output).
  void skip(const std::string& name) const;

 private:
  std::string source_;
  // An opened file is read when a tensor is asked for, so loading holds one tensor's stored
  // bytes at a time next to the layers' converted copies, never the whole file.
  std::shared_ptr<const WeightsSource> bytes_;
  uint64_t data_offset_ = 0, file_size_ = 0;
  std::map<std::string, std::string> metadata_;
  std::map<std::string, TensorEntry> entries_;
  std::shared_ptr<std::set<std::string>> used_ = std::make_shared<std::set<std::string>>();
  void parse();
  void read_floats(const TensorEntry& e, float* dst) const;  // e's values as float32
};

}  // namespace mmism
