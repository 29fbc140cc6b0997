// Finding scenes and frames on disk (docs/data.md): 3DOD layout `<id>/<id>_frames/lowres_wide`,
// raw layout `<id>/lowres_wide`; a path is one scene folder or a folder of scene folders.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "src/io/file_probe.h"
#include "src/io/scene.h"

namespace mmism::io {
namespace fs = std::filesystem;

bool parse_timestamp_ms(const std::string& ts, long long* ms) {
  // Digits with an optional sign and an optional fraction; rounded half up to milliseconds.
  // Parsed by hand so "305.244" is exactly 305244, never 305243.999...
  size_t i = 0;
  bool neg = false;
  if (i < ts.size() && (ts[i] == '-' || ts[i] == '+')) neg = ts[i++] == '-';
  long long whole = 0;
  int ndig = 0;
  while (i < ts.size() && std::isdigit(static_cast<unsigned char>(ts[i]))) {
    if (whole > 1000000000000LL) return false;
    whole = whole * 10 + (ts[i++] - '0');
    ++ndig;
  }
  long long frac = 0;  // first three decimals
  int nfrac = 0;
  bool round_up = false;
  if (i < ts.size() && ts[i] == '.') {
    ++i;
    while (i < ts.size() && std::isdigit(static_cast<unsigned char>(ts[i]))) {
      if (nfrac < 3) frac = frac * 10 + (ts[i] - '0');
      else if (nfrac == 3) round_up = ts[i] >= '5';
      ++nfrac;
      ++i;
    }
  }
  if (i != ts.size() || (ndig == 0 && nfrac == 0)) return false;
  for (int k = nfrac; k < 3; ++k) frac *= 10;
  long long v = whole * 1000 + frac + (round_up ? 1 : 0);
  *ms = neg ? -v : v;
  return true;
}

std::string format_timestamp_ms(long long ms) {
  char buf[48];
  const bool neg = ms < 0;
  const long long a = neg ? -ms : ms;
  std::snprintf(buf, sizeof buf, "%s%lld.%03lld", neg ? "-" : "", a / 1000, a % 1000);
  return buf;
}

std::string normalize_label(const std::string& label) {
  std::string s = label;
  for (char& c : s)
    if (c == ' ' || c == '-' || c == '/') c = '_';
  return s;
}

std::string frame_path(const Scene& scene, const FrameRef& f, const std::string& subdir,
                       const std::string& ext) {
  return (fs::path(scene.frames_dir) / subdir / (scene.video_id + "_" + f.ts + ext)).string();
}

namespace {

// Something is at `p` (possibly unreadable: a symlink loop, no permission): the readers then
// report what is wrong with it instead of the file being silently taken as absent.
bool something_at(const fs::path& p) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(p, ec);
  return !ec ? fs::exists(st) : ec != std::errc::no_such_file_or_directory;
}
bool is_folder_entry(const fs::directory_entry& e) {
  std::error_code ec;
  return e.is_directory(ec);  // a broken link or loop is not a folder: it stays a frame
}

struct Candidate {
  std::string prefix;  // video id in the file name
  FrameRef frame;
  long long ms = 0;
};

// `<prefix>_<ts>.png` with a numeric ts; anything else in the folder is ignored.
bool parse_rgb_name(const std::string& name, Candidate* c) {
  const std::string ext = ".png";
  if (name.size() <= ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
    return false;
  const std::string stem = name.substr(0, name.size() - ext.size());
  const size_t us = stem.rfind('_');
  if (us == std::string::npos || us == 0 || us + 1 >= stem.size()) return false;
  c->prefix = stem.substr(0, us);
  c->frame.ts = stem.substr(us + 1);
  if (!parse_timestamp_ms(c->frame.ts, &c->ms)) return false;
  c->frame.time = static_cast<double>(c->ms) / 1000.0;
  return true;
}

// Scene at `dir` if it has a lowres_wide folder in either layout; false otherwise.
bool try_scene(const fs::path& dir, Scene* out) {
  // "scene/", "." and "..": the name of the folder itself
  fs::path norm = fs::absolute(dir).lexically_normal();
  if (norm.filename().empty()) norm = norm.parent_path();
  const std::string folder = norm.filename().string();
  fs::path frames_dir;
  std::string id_hint;
  if (folder_at(dir / (folder + "_frames") / "lowres_wide")) {
    frames_dir = dir / (folder + "_frames");
    id_hint = folder;
  } else if (folder_at(dir / "lowres_wide")) {
    frames_dir = dir;
    id_hint = folder;
  } else {
    // 3DOD layout whose folder was renamed: exactly the `<id>_frames` subfolder tells the id.
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string n = it->path().filename().string();
      if (n.size() > 7 && n.compare(n.size() - 7, 7, "_frames") == 0 &&
          folder_at(it->path() / "lowres_wide")) {
        frames_dir = it->path();
        id_hint = n.substr(0, n.size() - 7);
        break;
      }
    }
    if (frames_dir.empty()) return false;
  }

  std::vector<Candidate> cands;
  std::error_code ec;
  const fs::path rgb_dir = frames_dir / "lowres_wide";
  for (fs::directory_iterator it(rgb_dir, ec), end; !ec && it != end; it.increment(ec)) {
    Candidate c;
    // Every frame-named entry but a folder is a frame: an unreadable one fails when loaded.
    if (is_folder_entry(*it) || !parse_rgb_name(it->path().filename().string(), &c)) continue;
    c.frame.rgb_path = it->path().string();
    cands.push_back(std::move(c));
  }
  if (ec) throw SceneError(rgb_dir.string() + ": cannot list folder: " + ec.message());

  // The video id is the folder's name; if no file carries it (renamed folder), the prefix of
  // the alphabetically first frame file is taken instead.
  std::string id = id_hint;
  if (!cands.empty() &&
      std::none_of(cands.begin(), cands.end(), [&](const Candidate& c) { return c.prefix == id; })) {
    id = std::min_element(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
           return a.frame.rgb_path < b.frame.rgb_path;
         })->prefix;
  }
  Scene s;
  s.video_id = id;
  s.dir = dir.string();
  s.frames_dir = frames_dir.string();
  std::vector<std::pair<long long, FrameRef>> frames;
  for (auto& c : cands)
    if (c.prefix == id) frames.emplace_back(c.ms, std::move(c.frame));
  std::sort(frames.begin(), frames.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first < b.first : a.second.ts < b.second.ts;
  });
  for (auto& f : frames) s.frames.push_back(std::move(f.second));
  const fs::path ann = dir / (id + "_3dod_annotation.json");
  if (something_at(ann)) s.annotation_path = ann.string();
  const fs::path traj = frames_dir / "lowres_wide.traj";
  if (something_at(traj)) s.traj_path = traj.string();
  *out = std::move(s);
  return true;
}

}  // namespace

std::vector<Scene> find_scenes(const std::string& scene_or_root) {
  const fs::path root(scene_or_root);
  if (scene_or_root.empty()) throw SceneError("no scene folder given");
  if (!folder_at(root)) {
    std::error_code ec;
    throw SceneError(scene_or_root + (fs::exists(root, ec) ? ": not a folder" : ": no such folder"));
  }
  Scene one;
  if (try_scene(root, &one)) {
    if (one.frames.empty())
      throw SceneError(one.frames_dir + "/lowres_wide: no frames (<id>_<ts>.png) found");
    return {one};
  }
  std::vector<fs::path> subdirs;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec))
    if (folder_at(it->path())) subdirs.push_back(it->path());
  if (ec) throw SceneError(scene_or_root + ": cannot list folder: " + ec.message());
  std::sort(subdirs.begin(), subdirs.end());
  std::vector<Scene> scenes;
  for (const auto& d : subdirs) {
    Scene s;
    if (try_scene(d, &s) && !s.frames.empty()) scenes.push_back(std::move(s));
  }
  if (scenes.empty())
    throw SceneError(scene_or_root +
                     ": no scenes found (expected <id>/<id>_frames/lowres_wide/ or "
                     "<id>/lowres_wide/ with <id>_<ts>.png frames, or a folder of such scenes)");
  std::stable_sort(scenes.begin(), scenes.end(),
                   [](const Scene& a, const Scene& b) { return a.video_id < b.video_id; });
  return scenes;
}

}  // namespace mmism::io
