// `mmism eval --pred DIR --gt SCENE_OR_ROOT [--json FILE] [--baseline lidar-bilinear|lidar-nearest]`:
// the table on stdout (with the baseline's depth row beside the model's), everything in --json. Exit 0 when every file read (missing prediction files are counted, not failures),
// 1 when some file was unreadable (listed), 2 for an unusable --pred / --gt or --json path.
#include <exception>

#include "src/eval/evaluate.h"
#include "src/io/scene.h"
#include "src/io/synth.h"
#include "tools/cli/commands.h"

namespace mmism::cli {

int cmd_eval(const std::string& pred, const std::string& gt, const std::string& json_path,
             const std::string& baseline, std::ostream& out, std::ostream& err) {
  eval::EvalOptions opt;
  if (!baseline.empty()) {
    try {
      opt.baseline = eval::parse_depth_baseline(baseline);
    } catch (const std::exception& e) {
      err << "mmism eval: --baseline: " << e.what() << "\n";
      return kUsage;
    }
  }
  eval::EvalReport rep;
  try {
    rep = eval::evaluate(pred, gt, opt);
  } catch (const io::SceneError& e) {
    err << "mmism eval: " << e.what() << "\n";
    return kUsage;
  } catch (const std::exception& e) {
    err << "mmism eval: " << e.what() << "\n";
    return kUsage;
  }
  out << eval::format_report(rep);
  if (!json_path.empty()) {
    try {
      io::write_text_atomic(json_path, eval::report_json(rep));
      out << "wrote " << json_path << "\n";
    } catch (const std::exception& e) {
      err << "mmism eval: " << e.what() << "\n";
      return kUsage;
    }
  }
  return rep.errors.empty() ? kOk : kSomeFailed;
}

}  // namespace mmism::cli
