#include "src/weights/describe.h"

#include "src/weights/model_limits.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

namespace mmism {

namespace {

std::string human_bytes(uint64_t b) {
  char buf[32];
  if (b >= 1024ull * 1024) std::snprintf(buf, sizeof buf, "%.1f MiB", b / (1024.0 * 1024.0));
  else if (b >= 1024) std::snprintf(buf, sizeof buf, "%.1f KiB", b / 1024.0);
  else std::snprintf(buf, sizeof buf, "%llu B", (unsigned long long)b);
  return buf;
}

void add_unique(std::vector<std::string>& v, const std::vector<std::string>& more) {
  for (const auto& m : more)
    if (std::find(v.begin(), v.end(), m) == v.end()) v.push_back(m);
}

}  // namespace

std::vector<std::string> task_prefixes(const std::string& task, const Config& c) {
  if (task == "depth") return {"backbone_rgb.", "backbone_spd.", "head_depth."};
  if (task == "seg") return {"backbone_rgb.", "neck.", "head_seg."};
  if (task == "pose") return {"backbone_rgb.", "neck.", "head_pose."};
  if (task == "ego") return {"backbone_rgb.", "backbone_spd.", "head_egomotion."};
  if (task == "det") {
    std::vector<std::string> p = task_prefixes("depth", c);
    if (c.semantic_fusion) add_unique(p, task_prefixes("seg", c));
    add_unique(p, {"backbone_pc."});
    if (c.semantic_fusion) add_unique(p, {"fusion."});
    add_unique(p, {"vgen.", "pnet."});
    return p;
  }
  return {};
}

std::string describe_weights(const WeightsFile& w) {
  const Config c = parse_config(w.config_json(), w.source());
  std::ostringstream o;
  o << "file:       " << w.source() << "\n";
  o << "size:       " << w.file_size() << " bytes (" << human_bytes(w.file_size()) << ")\n";
  o << "checksum:   " << w.checksum() << " (FNV-1a 64)\n";
  o << "format:     mmism, format_version " << w.metadata().at("format_version") << "\n";

  struct PerDtype { size_t tensors = 0; uint64_t values = 0, bytes = 0; };
  std::map<std::string, PerDtype> per;
  uint64_t params = 0;
  size_t selftest = 0;
  for (const std::string& n : w.names()) {
    const TensorEntry& e = w.entry(n);
    uint64_t values = uint64_t(shape_numel(e.shape));
    if (n.rfind("selftest.", 0) == 0) {
      ++selftest;
      continue;  // not model parameters
    }
    PerDtype& p = per[dtype_name(e.dtype)];
    ++p.tensors;
    p.values += values;
    p.bytes += e.end - e.begin;
    params += values;
  }
  o << "tensors:    " << w.tensor_count() << " (" << (w.tensor_count() - selftest) << " model, " << selftest
    << " self-test), " << params << " parameters\n";
  for (const auto& [dt, p] : per)
    o << "  " << dt << ":" << std::string(dt.size() < 4 ? 5 - dt.size() : 1, ' ') << p.tensors << " tensors, "
      << p.values << " values, " << human_bytes(p.bytes) << "\n";
  o << "dtype:      ";
  if (per.empty()) o << "(no tensors)";
  else {
    bool first = true;
    for (const auto& kv : per) o << (first ? "" : " + ") << kv.first, first = false;
  }
  o << "\n";

  o << "tasks:      ";
  for (size_t i = 0; i < c.tasks.size(); ++i) o << (i ? ", " : "") << c.tasks[i];
  o << (c.tasks.empty() ? "(none)\n" : "\n");
  for (const std::string& t : c.tasks) {
    std::vector<std::string> missing;
    for (const auto& p : task_prefixes(t, c))
      if (!w.has_prefix(p)) missing.push_back(p);
    o << "  " << t << ": ";
    if (missing.empty()) {
      o << "tensors present\n";
    } else {
      o << "MISSING tensors under";
      for (const auto& m : missing) o << " " << m;
      o << "\n";
    }
  }
  const auto ri = w.metadata().find("random_init");
  if (ri != w.metadata().end() && ri->second == "true")
    o << "weights:    RANDOM (random_init = true): untrained test weights, outputs are noise\n";
  // What Model::load would refuse (non-finite tensors, values the model cannot run), said here
  // too so `mmism info` never shows a broken file as fine.
  try {
    check_config_runnable(c, w.source());
    check_memory_estimate(c, w.file_size(), kDefaultMemoryLimitMb, w.source());
    check_tensors_finite(w);
    o << "loadable:   yes\n";
  } catch (const WeightsError& e) {
    o << "loadable:   NO: " << e.what() << "\n";
  }
  o << "selftest:   " << (selftest ? "yes (" + std::to_string(selftest) + " tensors)" : std::string("no")) << "\n";
  for (const auto& [k, v] : w.metadata())
    if (k != "format" && k != "format_version" && k != "config") o << "metadata:   " << k << " = " << v << "\n";
  // One line per key (compact JSON), so the 150 class names do not take 150 lines.
  o << "config:\n";
  const nlohmann::json cj = nlohmann::json::parse(config_to_json(c));
  for (auto it = cj.begin(); it != cj.end(); ++it) o << "  " << it.key() << ": " << it.value().dump() << "\n";
  return o.str();
}

}  // namespace mmism
