// Weighted fusion of resampled maps (BiFPN's fast normalised fusion, docs/model.md §3):
// out = act(w_0 * r_0(x_0) + w_1 * r_1(x_1) + ...), summed in input order, where each r_i keeps
// the map, upsamples it by nearest x2, or max-pools it 3x3 / stride 2 / padding 1 (a padded
// cell never wins). The resampling is read on the fly: nothing is materialised.
#pragma once
#include "src/kernels/activation.h"
#include "src/runtime/tensor.h"

namespace mmism {

enum class Resample { Same, NearestUp2, MaxPool3s2 };

struct FusionInput {
  ConstCHW x;  // out.c channels; out's size, half of it (NearestUp2) or twice it (MaxPool3s2)
  Resample how = Resample::Same;
  float weight = 1.f;
};

// Throws std::invalid_argument when an input's size does not fit its resampling. Whole
// channels are split over the threads.
void weighted_fusion(const FusionInput* in, int n, CHW out, Act act, int threads);

}  // namespace mmism
