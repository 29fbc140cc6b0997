// Steps 1 and 3 of docs/model.md §8: the valid pixels of the predicted depth in raster order
// and the fixed-size sample of them (index i of N takes valid pixel floor(i*M/N)).
#pragma once
#include <cstdint>

namespace mmism {

// Writes the raster indices (v*w + u) of pixels with min_depth < d < max_depth (NaN and inf
// fail the test) to `out` (capacity h*w) and returns their count M.
int valid_pixels(const float* depth, int h, int w, float min_depth, float max_depth, int32_t* out);

// sample[i] = valid[floor(i*M/N)] for i < N (integer arithmetic; repeats pixels when M < N).
// M must be > 0.
void sample_pixels(const int32_t* valid, int M, int N, int32_t* sample);

}  // namespace mmism
