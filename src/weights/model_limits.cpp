// Load-time limits of a model: see model_limits.h.
#include "src/weights/model_limits.h"

#include <cmath>
#include <cstring>

namespace mmism {
namespace {

[[noreturn]] void fail_key(const std::string& source, const std::string& key, const std::string& what) {
  throw WeightsError(source + ": config key '" + key + "': " + what);
}

// Index of the first element whose exponent bits are all ones (Inf or NaN), or -1.
int64_t first_non_finite(DType dt, const uint8_t* p, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) {
    if (dt == DType::F32) {
      uint32_t b;
      std::memcpy(&b, p + 4 * i, 4);
      if ((b & 0x7F800000u) == 0x7F800000u) return int64_t(i);
    } else {
      uint16_t b;
      std::memcpy(&b, p + 2 * i, 2);
      const uint16_t exp = dt == DType::F16 ? 0x7C00 : 0x7F80;
      if ((b & exp) == exp) return int64_t(i);
    }
  }
  return -1;
}

}  // namespace

void check_tensors_finite(const WeightsFile& w) {
  for (const std::string& name : w.names()) {
    const TensorEntry& e = w.entry(name);
    const uint64_t n = (e.end - e.begin) / (e.dtype == DType::F32 ? 4 : 2);
    const int64_t bad = first_non_finite(e.dtype, w.stored_bytes(name).data(), n);
    if (bad >= 0)
      throw WeightsError(w.source() + ": tensor '" + name + "': element " + std::to_string(bad) + " of " +
                         std::to_string(n) + " is NaN or infinite (a broken export or training run)");
  }
}

void check_config_runnable(const Config& c, const std::string& src) {
  for (const char* k : {"input_height", "input_width"}) {
    const int v = std::string(k) == "input_height" ? c.input_height : c.input_width;
    if (v > 4096) fail_key(src, k, std::to_string(v) + " exceeds 4096");
  }
  if (c.min_depth < 1e-3f) fail_key(src, "min_depth", "must be >= 0.001 (1 mm, the depth PNGs' resolution)");
  if (c.max_depth > 65.535f) fail_key(src, "max_depth", "must be <= 65.535 (the 16-bit millimetre depth PNGs)");
  for (float s : c.rgb_std)
    if (!(s >= 1e-3f && s <= 1e3f)) fail_key(src, "rgb_std", "values must be in [0.001, 1000]");
  for (float m : c.rgb_mean)
    if (!(std::fabs(m) <= 1e3f)) fail_key(src, "rgb_mean", "values must be in [-1000, 1000]");
  if (c.seg_class_names.size() > 256)
    fail_key(src, "seg_class_names", std::to_string(c.seg_class_names.size()) +
                                         " classes, at most 256 (labels are written as 8-bit PNGs)");
  const std::pair<const char*, float> thresholds[] = {{"pose_joint_threshold", c.pose_joint_threshold},
                                                      {"pose_score_threshold", c.pose_score_threshold},
                                                      {"det_objectness_threshold", c.det_objectness_threshold}};
  for (const auto& t : thresholds)
    if (!(t.second >= 0 && t.second <= 1)) fail_key(src, t.first, "must be in [0, 1] (it is compared with a score)");
  if (!(c.pose_snap_ratio <= 100)) fail_key(src, "pose_snap_ratio", "must be <= 100");
  if (c.has_task("pose")) {
    if (c.pose_num_joints != 17) fail_key(src, "pose_num_joints", "must be 17 (COCO keypoints)");
    const int64_t cells = int64_t(c.input_height / 4) * (c.input_width / 4);
    if (c.pose_top_k > cells)
      fail_key(src, "pose_top_k", std::to_string(c.pose_top_k) + " exceeds the " + std::to_string(cells) +
                                      " heatmap cells");
  }
  if (c.has_task("det")) {
    const int64_t pixels = int64_t(c.input_height) * c.input_width;
    if (c.num_points > pixels)
      fail_key(src, "num_points", std::to_string(c.num_points) + " exceeds the " + std::to_string(pixels) +
                                      " input pixels the points come from");
    if (c.num_proposal > 1024)
      fail_key(src, "num_proposal", std::to_string(c.num_proposal) +
                                        " exceeds the 1024 seeds proposals are sampled from");
    if (c.det_min_points_in_box > c.num_points) fail_key(src, "det_min_points_in_box", "exceeds num_points");
    if (c.num_heading_bin > 360) fail_key(src, "num_heading_bin", "must be <= 360");
    if (c.det_class_names.size() > 1024) fail_key(src, "det_class_names", "more than 1024 classes");
  }
}

int64_t estimate_run_bytes(const Config& c, uint64_t weights_file_bytes) {
  // Floats kept per input pixel across the 2D stages (backbone, neck, heads at stride 1-4 with
  // their scratch), per 3D point (coordinates, features, sampling distances) and per proposal
  // (16 grouped neighbours x 259 features plus the MLPs' widths).
  constexpr int64_t kFloatsPerPixel = 256, kFloatsPerPoint = 16, kFloatsPerProposal = 16 * 260 * 2;
  const int64_t pixels = int64_t(c.input_height) * c.input_width;
  int64_t floats = pixels * kFloatsPerPixel;
  if (c.has_task("det")) floats += int64_t(c.num_points) * kFloatsPerPoint + int64_t(c.num_proposal) * kFloatsPerProposal;
  return floats * 4 + int64_t(weights_file_bytes) * 2;
}

void check_memory_estimate(const Config& c, uint64_t weights_file_bytes, int64_t limit_mb,
                           const std::string& source) {
  if (limit_mb <= 0) return;
  const int64_t need = estimate_run_bytes(c, weights_file_bytes);
  if (need > limit_mb * 1024 * 1024)
    throw WeightsError(source + ": a run with this config (input " + std::to_string(c.input_width) + "x" +
                       std::to_string(c.input_height) + ", " + std::to_string(c.num_points) + " points, " +
                       std::to_string(c.num_proposal) + " proposals) needs about " +
                       std::to_string(need / (1024 * 1024)) + " MB, above the limit of " +
                       std::to_string(limit_mb) + " MB (raise Options::memory_limit_mb / --memory-limit-mb)");
}

}  // namespace mmism
