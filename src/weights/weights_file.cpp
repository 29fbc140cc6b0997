// Validating safetensors reader (weights_format/SPEC.md). open() reads the header only; parse()
// checks every rule of the spec before any tensor is handed out, so the accessors below can
// trust the entries (offsets inside the file, sizes consistent) and read each tensor's bytes
// from the file when asked (pread: a file that shrinks meanwhile is a read error, not a crash
// as it would be through a memory map).
#include "src/weights/weights_file.h"

#include <algorithm>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "src/weights/float_convert.h"
#include "src/weights/json_strict.h"

namespace mmism {

class WeightsSource {
 public:
  virtual ~WeightsSource() = default;
  virtual uint64_t size() const = 0;
  // Reads [offset, offset + n) into dst (inside size(); parse() checks the offsets); throws
  // WeightsError naming the file.
  virtual void read(uint64_t offset, size_t n, void* dst) const = 0;
};

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw WeightsError(source + ": " + what);
}

// An open file, its size fixed at open.
class FileSource : public WeightsSource {
 public:
  FileSource(int fd, uint64_t size, std::string path) : fd_(fd), size_(size), path_(std::move(path)) {}
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  void read(uint64_t offset, size_t n, void* dst) const override {
    auto* out = static_cast<char*>(dst);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, out, n, off_t(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) fail(path_, std::string("read error: ") + std::strerror(errno));
      if (got == 0) fail(path_, "read error: the file ended early (changed while loading?)");
      out += got;
      offset += uint64_t(got);
      n -= size_t(got);
    }
  }

 private:
  int fd_;
  uint64_t size_;
  std::string path_;
};

// from_memory: a copy of the caller's bytes.
class MemorySource : public WeightsSource {
 public:
  MemorySource(const void* data, size_t size) : bytes_(static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size) {}
  uint64_t size() const override { return bytes_.size(); }
  void read(uint64_t offset, size_t n, void* dst) const override {
    if (n) std::memcpy(dst, bytes_.data() + offset, n);
  }

 private:
  std::vector<uint8_t> bytes_;
};

constexpr uint64_t kHeaderCap = 100ull * 1024 * 1024;  // as safetensors
constexpr uint64_t kMaxDim = std::numeric_limits<int32_t>::max();  // dims feed int kernels

[[noreturn]] void fail_tensor(const std::string& source, const std::string& tensor,
                              const std::string& what) {
  throw WeightsError(source + ": tensor '" + tensor + "': " + what);
}

size_t dtype_size(DType d) { return d == DType::F32 ? 4 : 2; }

bool parse_dtype(const std::string& s, DType* out) {
  if (s == "F32") *out = DType::F32;
  else if (s == "F16") *out = DType::F16;
  else if (s == "BF16") *out = DType::BF16;
  else return false;
  return true;
}

// A JSON non-negative integer (not a float, not a bool), or false.
bool as_uint(const nlohmann::json& j, uint64_t* out) {
  if (j.is_number_unsigned()) {
    *out = j.get<uint64_t>();
    return true;
  }
  if (j.is_number_integer()) {
    int64_t v = j.get<int64_t>();
    if (v < 0) return false;
    *out = static_cast<uint64_t>(v);
    return true;
  }
  return false;
}

bool mul_overflows(uint64_t a, uint64_t b, uint64_t* out) {
  return __builtin_mul_overflow(a, b, out);
}

TensorEntry parse_entry(const std::string& src, const std::string& name, const nlohmann::json& j) {
  if (name.empty()) fail(src, "empty tensor name in header");
  if (!j.is_object()) fail_tensor(src, name, "header entry is not an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k != "dtype" && k != "shape" && k != "data_offsets")
      fail_tensor(src, name, "unknown field '" + k + "'");
  }
  TensorEntry e;
  e.name = name;
  auto dt = j.find("dtype");
  if (dt == j.end()) fail_tensor(src, name, "missing 'dtype'");
  if (!dt->is_string()) fail_tensor(src, name, "'dtype' is not a string");
  if (!parse_dtype(dt->get<std::string>(), &e.dtype))
    fail_tensor(src, name, "unknown dtype '" + dt->get<std::string>() + "' (expected F32, F16 or BF16)");

  auto sh = j.find("shape");
  if (sh == j.end()) fail_tensor(src, name, "missing 'shape'");
  if (!sh->is_array()) fail_tensor(src, name, "'shape' is not an array");
  bool has_zero = false;
  for (const auto& d : *sh) {
    uint64_t v;
    if (!as_uint(d, &v)) fail_tensor(src, name, "'shape' holds a value that is not a non-negative integer");
    if (v > kMaxDim) fail_tensor(src, name, "dimension " + std::to_string(v) + " too large");
    has_zero |= v == 0;
    e.shape.push_back(static_cast<int64_t>(v));
  }
  // The product of the non-zero dimensions must fit in int64 even when a zero dimension makes
  // the tensor empty: then every partial product (shape_numel, loops over dims) fits too.
  uint64_t nonzero = 1;
  for (int64_t v : e.shape)
    if (v != 0 && (mul_overflows(nonzero, static_cast<uint64_t>(v), &nonzero) ||
                   nonzero > uint64_t(std::numeric_limits<int64_t>::max())))
      fail_tensor(src, name, "shape element count overflows");
  const uint64_t numel = has_zero ? 0 : nonzero;
  uint64_t nbytes;
  if (mul_overflows(numel, dtype_size(e.dtype), &nbytes))
    fail_tensor(src, name, "shape byte size overflows");

  auto off = j.find("data_offsets");
  if (off == j.end()) fail_tensor(src, name, "missing 'data_offsets'");
  if (!off->is_array() || off->size() != 2)
    fail_tensor(src, name, "'data_offsets' is not an array [begin, end]");
  if (!as_uint((*off)[0], &e.begin) || !as_uint((*off)[1], &e.end))
    fail_tensor(src, name, "'data_offsets' holds a value that is not a non-negative integer");
  if (e.begin > e.end)
    fail_tensor(src, name, "data_offsets begin " + std::to_string(e.begin) + " > end " + std::to_string(e.end));
  if (e.end - e.begin != nbytes)
    fail_tensor(src, name, "shape " + shape_str(e.shape) + " x " + dtype_name(e.dtype) + " needs " +
                               std::to_string(nbytes) + " bytes but data_offsets span " +
                               std::to_string(e.end - e.begin));
  return e;
}

}  // namespace

const char* dtype_name(DType d) {
  switch (d) {
    case DType::F32: return "F32";
    case DType::F16: return "F16";
    case DType::BF16: return "BF16";
  }
  return "?";
}

WeightsFile WeightsFile::open(const std::string& path) {
  // O_NONBLOCK: a FIFO is refused below instead of waiting for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) fail(path, "cannot open file (does not exist)");
    fail(path, std::string("cannot open file: ") + std::strerror(errno));
  }
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail(path, "not a regular file");
  }
  WeightsFile w;
  w.source_ = path;
  w.bytes_ = std::make_shared<FileSource>(fd, uint64_t(st.st_size), path);
  w.parse();
  return w;
}

WeightsFile WeightsFile::from_memory(const void* data, size_t size, const std::string& name) {
  WeightsFile w;
  w.source_ = name;
  w.bytes_ = std::make_shared<MemorySource>(data, size);
  w.parse();
  return w;
}

void WeightsFile::parse() {
  const std::string& src = source_;
  file_size_ = bytes_->size();
  if (file_size_ < 8)
    fail(src, "not a safetensors file: too short (" + std::to_string(file_size_) + " bytes; a weights file starts with an 8-byte header length)");
  uint8_t len[8];
  bytes_->read(0, 8, len);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | len[i];
  if (n > kHeaderCap)
    fail(src, "not a safetensors file: header length " + std::to_string(n) + " exceeds the 100 MB cap");
  if (n > file_size_ - 8)
    fail(src, "not a safetensors file (or a truncated one): header length " + std::to_string(n) +
                  " exceeds the file size " + std::to_string(file_size_));
  data_offset_ = 8 + n;
  const uint64_t data_size = file_size_ - data_offset_;

  std::string header_text(size_t(n), '\0');
  bytes_->read(8, size_t(n), header_text.data());
  nlohmann::json header = parse_json_strict(header_text.data(), n, src, "header");
  if (!header.is_object()) fail(src, "header is not a JSON object");

  // __metadata__
  auto meta = header.find("__metadata__");
  if (meta == header.end()) fail(src, "header has no __metadata__ (not an mmism weights file)");
  if (!meta->is_object()) fail(src, "__metadata__ is not an object");
  for (auto it = meta->begin(); it != meta->end(); ++it) {
    if (!it->is_string()) fail(src, "__metadata__ value '" + it.key() + "' is not a string");
    metadata_[it.key()] = it->get<std::string>();
  }
  auto fmt = metadata_.find("format");
  if (fmt == metadata_.end()) fail(src, "__metadata__ has no 'format' (not an mmism weights file)");
  if (fmt->second != "mmism") fail(src, "__metadata__ format is '" + fmt->second + "', expected 'mmism'");
  auto ver = metadata_.find("format_version");
  if (ver == metadata_.end()) fail(src, "__metadata__ has no 'format_version'");
  if (ver->second != "1")
    fail(src, "unsupported format_version '" + ver->second + "' (this reader knows version 1)");
  auto cfg = metadata_.find("config");
  if (cfg == metadata_.end()) fail(src, "__metadata__ has no 'config'");
  nlohmann::json cj = parse_json_strict(cfg->second.data(), cfg->second.size(), src, "config");
  if (!cj.is_object()) fail(src, "config is not a JSON object");

  // Tensors
  std::vector<const TensorEntry*> order;
  for (auto it = header.begin(); it != header.end(); ++it) {
    if (it.key() == "__metadata__") continue;
    TensorEntry e = parse_entry(src, it.key(), it.value());
    if (e.end > data_size)
      fail_tensor(src, e.name, "data_offsets end " + std::to_string(e.end) + " beyond the data section (" +
                                   std::to_string(data_size) + " bytes; truncated file?)");
    entries_.emplace(e.name, std::move(e));
  }
  order.reserve(entries_.size());
  for (const auto& kv : entries_) order.push_back(&kv.second);
  std::sort(order.begin(), order.end(), [](const TensorEntry* a, const TensorEntry* c) {
    return a->begin != c->begin ? a->begin < c->begin : a->end < c->end;
  });
  uint64_t pos = 0;
  for (const TensorEntry* e : order) {
    if (e->begin < pos) fail_tensor(src, e->name, "data overlaps the previous tensor");
    if (e->begin > pos)
      fail_tensor(src, e->name, "gap in the data section before this tensor (offset " + std::to_string(pos) +
                                    " to " + std::to_string(e->begin) + ")");
    pos = e->end;
  }
  if (pos != data_size)
    fail(src, "data section is " + std::to_string(data_size) + " bytes but tensors cover " + std::to_string(pos) +
                  " (trailing bytes or truncated file)");
}

const std::string& WeightsFile::config_json() const {
  auto it = metadata_.find("config");
  if (it == metadata_.end()) fail(source_, "__metadata__ has no 'config'");
  return it->second;
}

std::vector<std::string> WeightsFile::names() const {
  std::vector<std::string> out;
  out.reserve(entries_.size());
  for (const auto& kv : entries_) out.push_back(kv.first);
  return out;
}

bool WeightsFile::has_prefix(const std::string& prefix) const {
  auto it = entries_.lower_bound(prefix);
  return it != entries_.end() && it->first.compare(0, prefix.size(), prefix) == 0;
}

const TensorEntry& WeightsFile::entry(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) fail_tensor(source_, name, "not in the file");
  return it->second;
}

std::string WeightsFile::checksum() const {
  uint64_t h = 0xcbf29ce484222325ull;
  if (bytes_) {
    std::vector<uint8_t> chunk(size_t(std::min<uint64_t>(file_size_, 1u << 20)));
    for (uint64_t pos = 0; pos < file_size_; pos += chunk.size()) {
      const size_t n = size_t(std::min<uint64_t>(chunk.size(), file_size_ - pos));
      bytes_->read(pos, n, chunk.data());
      for (size_t i = 0; i < n; ++i) {
        h ^= chunk[i];
        h *= 0x100000001b3ull;
      }
    }
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void WeightsFile::read_floats(const TensorEntry& e, float* dst) const {
  const size_t bytes = size_t(e.end - e.begin), n = bytes / dtype_size(e.dtype);
  if (e.dtype == DType::F32) {  // little-endian host (x86-64, aarch64): the bytes are the floats
    bytes_->read(data_offset_ + e.begin, bytes, dst);
    return;
  }
  std::vector<uint8_t> stored(bytes);
  bytes_->read(data_offset_ + e.begin, bytes, stored.data());
  convert_to_float(e.dtype, stored.data(), n, dst);
}

std::vector<float> WeightsFile::floats(const std::string& name) const {
  const TensorEntry& e = entry(name);
  used_->insert(name);
  std::vector<float> out(static_cast<size_t>((e.end - e.begin) / dtype_size(e.dtype)));
  read_floats(e, out.data());
  return out;
}

std::vector<float> WeightsFile::floats(const std::string& name, const Shape& expect) const {
  const TensorEntry& e = entry(name);
  if (e.shape != expect)
    fail_tensor(source_, name, "shape " + shape_str(e.shape) + ", expected " + shape_str(expect));
  return floats(name);
}

std::vector<uint8_t> WeightsFile::stored_bytes(const std::string& name) const {
  const TensorEntry& e = entry(name);
  std::vector<uint8_t> out(size_t(e.end - e.begin));
  bytes_->read(data_offset_ + e.begin, out.size(), out.data());
  return out;
}

Tensor WeightsFile::tensor(const std::string& name) const {
  const TensorEntry& e = entry(name);
  used_->insert(name);
  Tensor t(e.shape);
  if (t.numel() > 0) read_floats(e, t.data());
  return t;
}

void WeightsFile::skip(const std::string& name) const {
  if (has(name)) used_->insert(name);
}

void WeightsFile::check_all_used() const {
  std::vector<std::string> unused;
  for (const auto& kv : entries_)
    if (!used_->count(kv.first) && kv.first.compare(0, 9, "selftest.") != 0) unused.push_back(kv.first);
  if (unused.empty()) return;
  constexpr size_t kListed = 5;
  std::string list;
  for (size_t i = 0; i < unused.size() && i < kListed; ++i) list += (i ? ", " : "") + unused[i];
  if (unused.size() > kListed) list += ", ...";
  throw WeightsError(source_ + ": " + std::to_string(unused.size()) +
                     " tensor(s) not used by any layer of the model: " + list +
                     " (misnamed, or of a task the config does not list)");
}

}  // namespace mmism
