// Human-readable summary of a weights file for `mmism info`: file, size, checksum, format,
// tasks (and whether their tensors are present), tensor count per dtype, parameters, config.
#pragma once
#include <string>
#include <vector>

#include "src/weights/config.h"
#include "src/weights/weights_file.h"

namespace mmism {

// Throws WeightsError when the config is unusable (parse_config).
std::string describe_weights(const WeightsFile& w);

// The tensor-name prefixes a task needs (weights_format/SPEC.md, "Task -> tensor prefixes").
std::vector<std::string> task_prefixes(const std::string& task, const Config& c);

}  // namespace mmism
