// `mmism info FILE`: what a weights file holds (src/weights/describe.h). Exit 2 with the
// reader's message when the file is unusable.
#include <exception>

#include "src/kernels/isa.h"
#include "src/weights/describe.h"
#include "src/weights/weights_file.h"
#include "tools/cli/commands.h"

namespace mmism::cli {

int cmd_info(const std::string& path, std::ostream& out, std::ostream& err) {
  try {
    WeightsFile w = WeightsFile::open(path);
    out << describe_weights(w);
    out << "kernels:    " << kern::isa_summary() << "\n";  // the ISA this process runs them at
    return kOk;
  } catch (const WeightsError& e) {
    err << "mmism info: " << e.what() << "\n";
  } catch (const std::exception& e) {  // e.g. out of memory: still a clean exit
    err << "mmism info: " << path << ": " << e.what() << "\n";
  }
  return kUsage;
}

}  // namespace mmism::cli
