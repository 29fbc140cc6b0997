// F32 / F16 / BF16 little-endian bytes -> float32, exact (every F16 and BF16 value is a float).
#pragma once
#include <cstddef>
#include <cstdint>

#include "src/weights/weights_file.h"

namespace mmism {

float half_to_float(uint16_t h);
float bf16_to_float(uint16_t b);
// `src` needs no alignment; reads n elements of `d`.
void convert_to_float(DType d, const uint8_t* src, size_t n, float* dst);

}  // namespace mmism
