// Element-wise activations, applied in place. Fused into Conv2d via Conv2d::Spec::act.
#pragma once
#include <cstdint>

namespace mmism {

enum class Act { None, ReLU, ELU, SiLU, Sigmoid };

// x[i] = act(x[i]) for i < n. ELU uses alpha = 1.
void apply_act(Act act, float* x, int64_t n, int threads);

}  // namespace mmism
