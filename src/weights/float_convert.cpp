#include "src/weights/float_convert.h"

#include <cstring>

namespace mmism {

namespace {
float bits_to_float(uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
}  // namespace

float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1fu;
  uint32_t mant = h & 0x3ffu;
  if (exp == 0x1f) return bits_to_float(sign | 0x7f800000u | (mant << 13));  // inf / NaN (payload kept)
  if (exp == 0) {
    if (mant == 0) return bits_to_float(sign);  // +-0
    // Subnormal: normalise the mantissa.
    int e = -1;
    do {
      ++e;
      mant <<= 1;
    } while ((mant & 0x400u) == 0);
    mant &= 0x3ffu;
    return bits_to_float(sign | uint32_t(127 - 15 - e) << 23 | (mant << 13));
  }
  return bits_to_float(sign | (exp + (127 - 15)) << 23 | (mant << 13));
}

float bf16_to_float(uint16_t b) { return bits_to_float(uint32_t(b) << 16); }

void convert_to_float(DType d, const uint8_t* src, size_t n, float* dst) {
  switch (d) {
    case DType::F32:
      // Little-endian host (x86-64, aarch64): the bytes are the floats.
      if (n) std::memcpy(dst, src, n * 4);
      return;
    case DType::F16:
      for (size_t i = 0; i < n; ++i) dst[i] = half_to_float(uint16_t(src[2 * i] | (src[2 * i + 1] << 8)));
      return;
    case DType::BF16:
      for (size_t i = 0; i < n; ++i) dst[i] = bf16_to_float(uint16_t(src[2 * i] | (src[2 * i + 1] << 8)));
      return;
  }
}

}  // namespace mmism
