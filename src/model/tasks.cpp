// Tasks <-> "depth,seg,pose,det,ego" text, as used by the CLI (--tasks) and the config.
#include <cctype>
#include <string>

#include <mmism/mmism.h>

namespace mmism {

namespace {

struct Named { Task task; const char* name; };
// The fixed order of str() and of the config's task list.
constexpr Named kTasks[] = {{Task::Depth, "depth"}, {Task::Seg, "seg"}, {Task::Pose, "pose"},
                            {Task::Det, "det"}, {Task::Ego, "ego"}};
constexpr const char* kKnown = "(known: depth, seg, pose, det, ego, all)";

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

// One item of a task list, lower-cased and trimmed; throws Error for an unknown name.
Tasks parse_item(const std::string& item, const std::string& list) {
  if (item == "all") return Tasks::all();
  for (const Named& n : kTasks)
    if (item == n.name) return n.task;
  throw Error("unknown task '" + item + "' in \"" + list + "\" " + kKnown);
}

}  // namespace

Tasks Tasks::parse(const std::string& list) {
  Tasks t;
  size_t start = 0;
  bool any_item = false;
  while (start <= list.size()) {
    size_t comma = list.find(',', start);
    if (comma == std::string::npos) comma = list.size();
    std::string item = trim(list.substr(start, comma - start));
    for (char& ch : item) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (!item.empty()) {
      any_item = true;
      t |= parse_item(item, list);
    }
    start = comma + 1;
  }
  if (!any_item) throw Error("empty task list \"" + list + "\" " + kKnown);
  return t;
}

std::string Tasks::str() const {
  std::string s;
  for (const Named& n : kTasks) {
    if (!has(n.task)) continue;
    if (!s.empty()) s += ',';
    s += n.name;
  }
  return s;
}

}  // namespace mmism
