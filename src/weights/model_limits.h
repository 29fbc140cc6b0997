// What a loaded model can run, checked when a Model is built (after parse_config, which checks
// each key on its own): every tensor finite, config values within what the network and the
// output formats can hold, and an estimate of the run's memory against a cap the caller sets.
// Each check throws WeightsError naming the file and the tensor or key.
#pragma once
#include <cstdint>
#include <string>

#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {

// NaN or Inf anywhere (checked on the stored bits of F32 / F16 / BF16): names the first tensor
// and element. NaN weights otherwise give all-zero depth, class 0 and no boxes, silently.
void check_tensors_finite(const WeightsFile& w);

// Ranges derived from the model: input sides <= 4096; depth range within the 16-bit millimetre
// PNGs (1 mm .. 65.535 m); rgb_std in [1e-3, 1e3]; <= 256 seg classes (8-bit label PNGs);
// score thresholds in [0, 1]; with pose, 17 joints and pose_top_k <= the heatmap's cells; with
// det, num_points <= input pixels (one point per depth pixel), num_proposal <= 1024 (the seeds
// proposals are sampled from), det_min_points_in_box <= num_points, num_heading_bin <= 360.
void check_config_runnable(const Config& c, const std::string& source);

// Bytes a run is expected to need: the layers' float copies of the weights plus activations per
// input pixel, per point and per proposal (rounded up from the network's widest stages).
int64_t estimate_run_bytes(const Config& c, uint64_t weights_file_bytes);
// The default of Options::memory_limit_mb (include/mmism/mmism.h).
constexpr int64_t kDefaultMemoryLimitMb = 4096;
// Throws when estimate_run_bytes exceeds limit_mb megabytes (limit_mb <= 0: no limit).
void check_memory_estimate(const Config& c, uint64_t weights_file_bytes, int64_t limit_mb,
                           const std::string& source);

}  // namespace mmism
