// Tasks <-> "depth,seg,pose,det,ego" text, as used by the CLI (--tasks) and the config.
#include <cctype>
#include <string>

#include <mmism/mmism.h>

namespace mmism {

namespace {
std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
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
      if (item == "depth") t.depth = true;
      else if (item == "seg") t.seg = true;
      else if (item == "pose") t.pose = true;
      else if (item == "det") t.det = true;
      else if (item == "ego") t.ego = true;
      else if (item == "all") t = Tasks::all();
      else
        throw Error("unknown task '" + item + "' in \"" + list +
                    "\" (known: depth, seg, pose, det, ego, all)");
    }
    start = comma + 1;
  }
  if (!any_item) throw Error("empty task list \"" + list + "\" (known: depth, seg, pose, det, ego, all)");
  return t;
}

std::string Tasks::str() const {
  std::string s;
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!s.empty()) s += ',';
    s += name;
  };
  add(depth, "depth");
  add(seg, "seg");
  add(pose, "pose");
  add(det, "det");
  add(ego, "ego");
  return s;
}

}  // namespace mmism
