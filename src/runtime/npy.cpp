#include "src/runtime/npy.h"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace mmism {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

size_t dtype_size(const std::string& d) {
  if (d == "<f4" || d == "<i4") return 4;
  if (d == "<f8" || d == "<i8") return 8;
  if (d == "|u1" || d == "|b1") return 1;
  return 0;
}

std::string header_value(const std::string& h, const std::string& key) {
  size_t k = h.find("'" + key + "'");
  if (k == std::string::npos) return {};
  size_t colon = h.find(':', k);
  if (colon == std::string::npos) return {};
  size_t start = h.find_first_not_of(' ', colon + 1);
  if (start == std::string::npos) return {};
  char open = h[start];
  if (open == '\'') {
    size_t end = h.find('\'', start + 1);
    return end == std::string::npos ? std::string() : h.substr(start + 1, end - start - 1);
  }
  if (open == '(') {
    size_t end = h.find(')', start);
    return end == std::string::npos ? std::string() : h.substr(start + 1, end - start - 1);
  }
  size_t end = h.find_first_of(",}", start);
  return h.substr(start, end - start);
}

void write_raw(const std::string& path, const std::string& descr, const void* data, size_t elem,
               const Shape& shape) {
  std::ostringstream dict;
  dict << "{'descr': '" << descr << "', 'fortran_order': False, 'shape': (";
  for (size_t i = 0; i < shape.size(); ++i) dict << shape[i] << (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  if (!shape.empty() && shape.size() > 1) {}
  dict << "), }";
  std::string h = dict.str();
  size_t total = 10 + h.size() + 1;
  size_t pad = (64 - total % 64) % 64;
  h.append(pad, ' ');
  h.push_back('\n');
  std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) fail(path, "cannot open for writing");
    const char magic[] = "\x93NUMPY\x01\x00";
    f.write(magic, 8);
    uint16_t hl = static_cast<uint16_t>(h.size());
    f.put(char(hl & 0xff));
    f.put(char(hl >> 8));
    f.write(h.data(), h.size());
    f.write(static_cast<const char*>(data), std::streamsize(shape_numel(shape) * elem));
    if (!f) fail(path, "write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail(path, "cannot rename temp file");
}

}  // namespace

NpyArray read_npy(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open");
  char magic[8];
  if (!f.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0) fail(path, "not a .npy file");
  uint32_t hlen = 0;
  if (magic[6] == 1) {
    unsigned char b[2];
    if (!f.read(reinterpret_cast<char*>(b), 2)) fail(path, "truncated header");
    hlen = b[0] | (b[1] << 8);
  } else {
    unsigned char b[4];
    if (!f.read(reinterpret_cast<char*>(b), 4)) fail(path, "truncated header");
    hlen = b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
  }
  if (hlen > (1u << 20)) fail(path, "header too large");
  std::string h(hlen, '\0');
  if (!f.read(&h[0], hlen)) fail(path, "truncated header");
  NpyArray a;
  a.dtype = header_value(h, "descr");
  if (dtype_size(a.dtype) == 0) fail(path, "unsupported dtype '" + a.dtype + "'");
  if (header_value(h, "fortran_order") != "False") fail(path, "fortran order not supported");
  std::string shape = header_value(h, "shape");
  std::stringstream ss(shape);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    size_t s = tok.find_first_not_of(' ');
    if (s == std::string::npos) continue;
    a.shape.push_back(std::stoll(tok.substr(s)));
  }
  size_t n = static_cast<size_t>(a.numel()) * dtype_size(a.dtype);
  a.bytes.resize(n);
  if (n && !f.read(a.bytes.data(), std::streamsize(n))) fail(path, "truncated data");
  return a;
}

namespace {

// Every element of a, read as its dtype and converted to T (a C++ conversion: float -> int
// truncates toward zero).
template <class T>
std::vector<T> elements_as(const NpyArray& a) {
  const size_t n = static_cast<size_t>(a.numel());
  std::vector<T> out(n);
  const char* p = a.bytes.data();
  const std::string& dtype = a.dtype;
  for (size_t i = 0; i < n; ++i) {
    if (dtype == "<f4") { float v; std::memcpy(&v, p + 4 * i, 4); out[i] = static_cast<T>(v); }
    else if (dtype == "<f8") { double v; std::memcpy(&v, p + 8 * i, 8); out[i] = static_cast<T>(v); }
    else if (dtype == "<i4") { int32_t v; std::memcpy(&v, p + 4 * i, 4); out[i] = static_cast<T>(v); }
    else if (dtype == "<i8") { int64_t v; std::memcpy(&v, p + 8 * i, 8); out[i] = static_cast<T>(v); }
    else out[i] = static_cast<T>(static_cast<unsigned char>(p[i]));
  }
  return out;
}

}  // namespace

std::vector<float> NpyArray::to_float() const { return elements_as<float>(*this); }
std::vector<int64_t> NpyArray::to_int() const { return elements_as<int64_t>(*this); }

Tensor NpyArray::to_tensor() const {
  Tensor t(shape);
  std::vector<float> v = to_float();
  if (!v.empty()) std::memcpy(t.data(), v.data(), v.size() * sizeof(float));
  return t;
}

Tensor read_npy_tensor(const std::string& path) { return read_npy(path).to_tensor(); }

void write_npy(const std::string& path, const float* data, const Shape& shape) {
  write_raw(path, "<f4", data, 4, shape);
}
void write_npy(const std::string& path, const int32_t* data, const Shape& shape) {
  write_raw(path, "<i4", data, 4, shape);
}

}  // namespace mmism
