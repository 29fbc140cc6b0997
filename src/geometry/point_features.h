// Per-point input features of docs/model.md §8.4: colour float32(rgb)/255 - 0.5 and height
// above the floor estimate, z - percentile(z, 0.99) (numpy's linear percentile at q = 0.99
// percent, computed in float64 on the float32 z values; height = float32(z - p)).
#pragma once
#include <cstdint>

namespace mmism {

// rgb: interleaved 8-bit, pixels: raster indices; writes 3 floats per point at out + i*stride.
void colour_features(const uint8_t* rgb, const int32_t* pixels, int n, float* out, int stride);

// numpy.percentile(values.astype(float64), q_percent) with the default "linear" method.
// scratch: n doubles. n must be > 0.
double numpy_percentile(const float* values, int n, int stride, double q_percent, double* scratch);

// out[i*stride] = float(double(z[i*zstride]) - p).
void height_features(const float* z, int zstride, int n, double p, float* out, int stride);

}  // namespace mmism
