// `mmism dump`: one frame through the model, named stage tensors written as <out>/<name>.npy
// (float32; index tensors and labels as int32). The frame comes from a scene (--scene, --ts:
// read exactly as `mmism run` reads it, pose included) or from files (--rgb, --depth, --pincam:
// no pose). Other image sizes are resized to the model input as docs/model.md §0 says.
// `--list` prints every tensor name with its shape instead (on a blank frame if none is given).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "tools/cli/commands.h"
#include "tools/cli/suggest.h"
#include "src/io/scene.h"
#include "src/io/write.h"
#include <mmism/mmism.h>
#include "src/runtime/npy.h"

namespace mmism::cli {

namespace {

// Every name State::tensor answers: the stage names of docs/interfaces.md, a few extra
// intermediates, and the prepared inputs.
std::vector<std::string> dump_names() {
  std::vector<std::string> n = {"input.rgb", "input.sparse", "input.K", "input.pose"};
  for (int i = 1; i <= 5; ++i) n.push_back("backbone_rgb.c" + std::to_string(i));
  for (int i = 2; i <= 5; ++i) n.push_back("backbone_spd.s" + std::to_string(i));
  n.insert(n.end(), {"head_depth.disp0", "head_depth.depth"});
  for (int i = 2; i <= 5; ++i) n.push_back("neck.p" + std::to_string(i));
  n.insert(n.end(), {"head_seg.logits", "head_seg.prob", "head_seg.labels"});
  for (const char* h : {"hm", "wh", "reg", "hps", "hm_hp", "hp_offset"}) n.push_back(std::string("head_pose.") + h);
  n.insert(n.end(), {"head_pose.detections", "head_pose.joint_scores", "head_egomotion.pose", "det.points"});
  for (const char* part : {"_xyz", "_inds", "_features"})
    for (int k = 1; k <= 4; ++k) n.push_back("backbone_pc.sa" + std::to_string(k) + part);
  n.insert(n.end(), {"backbone_pc.fp2_features", "fusion.features", "vgen.vote_xyz", "vgen.vote_features",
                     "pnet.scores", "pnet.aggregated_xyz", "pnet.aggregated_inds", "det.proposal_boxes",
                     "det.proposal_counts", "det.boxes"});
  return n;
}

// A mid-grey frame with no LiDAR and a plausible K, for `--list` without a frame.
io::LoadedFrame blank_frame(int W, int H) {
  io::LoadedFrame f;
  f.width = W;
  f.height = H;
  f.rgb.assign(size_t(W) * H * 3, 128);
  f.fx = f.fy = 0.83f * float(W);
  f.cx = 0.5f * float(W - 1);
  f.cy = 0.5f * float(H - 1);
  return f;
}

bool is_index_tensor(const std::string& name) {
  auto ends = [&](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  return ends("_inds") || name == "head_seg.labels";
}

// Frame from loose files, read by the scene reader itself (the same decoding, resizing and K
// scaling as `mmism run`): the files are linked into a temporary raw-layout scene.
io::LoadedFrame frame_from_files(const DumpOptions& o, int W, int H) {
  char tmpl[] = "/tmp/mmism_dump_XXXXXX";
  if (!::mkdtemp(tmpl)) throw std::runtime_error("cannot make a temporary folder in /tmp");
  const std::string root = tmpl, id = "dump", scene = root + "/" + id, ts = "0.000";
  std::vector<std::string> made;
  auto link = [&](const std::string& target, const std::string& sub, const std::string& ext) {
    io::make_dirs(scene + "/" + sub);
    std::string at = scene + "/" + sub + "/" + id + "_" + ts + ext;
    char buf[PATH_MAX];
    if (!::realpath(target.c_str(), buf)) throw std::runtime_error(target + ": no such file");
    if (::symlink(buf, at.c_str()) != 0) throw std::runtime_error(at + ": cannot link");
    made.push_back(at);
    made.push_back(scene + "/" + sub);
  };
  auto cleanup = [&] {
    for (const auto& p : made) ::remove(p.c_str());
    ::rmdir(scene.c_str());
    ::rmdir(root.c_str());
  };
  try {
    link(o.rgb, "lowres_wide", ".png");
    link(o.pincam, "lowres_wide_intrinsics", ".pincam");
    if (!o.depth.empty()) link(o.depth, "lowres_depth", ".png");
    auto scenes = io::find_scenes(scene);
    if (scenes.size() != 1 || scenes[0].frames.size() != 1)
      throw std::runtime_error("internal: the temporary scene was not recognised");
    io::Trajectory none;
    io::LoadedFrame f = io::load_frame(scenes[0], scenes[0].frames[0], none, W, H);
    f.image_id = o.rgb;
    cleanup();
    return f;
  } catch (...) {
    cleanup();
    throw;
  }
}

io::LoadedFrame frame_from_scene(const DumpOptions& o, int W, int H) {
  auto scenes = io::find_scenes(o.scene);
  if (scenes.size() != 1)
    throw std::runtime_error(o.scene + ": expected one scene folder, found " + std::to_string(scenes.size()));
  const io::Scene& sc = scenes[0];
  const io::FrameRef* hit = nullptr;
  double t = 0;
  bool numeric = true;
  try {
    t = std::stod(o.ts);
  } catch (const std::exception&) {
    numeric = false;
  }
  for (const auto& fr : sc.frames)
    if (fr.ts == o.ts || (numeric && std::fabs(fr.time - t) < 5e-4)) {
      hit = &fr;
      break;
    }
  if (!hit) throw std::runtime_error(sc.dir + ": no frame with timestamp " + o.ts);
  io::Trajectory traj;
  if (!sc.traj_path.empty()) traj = io::Trajectory::load(sc.traj_path);
  return io::load_frame(sc, *hit, traj, W, H);
}

}  // namespace

int cmd_dump(const DumpOptions& o, std::ostream& out, std::ostream& err) {
  const bool from_scene = !o.scene.empty() || !o.ts.empty();
  const bool from_files = !o.rgb.empty() || !o.depth.empty() || !o.pincam.empty();
  const bool blank = o.list && !from_scene && !from_files;
  if (!blank && (from_scene == from_files || (from_scene && (o.scene.empty() || o.ts.empty())) ||
                 (from_files && (o.rgb.empty() || o.pincam.empty())))) {
    err << "mmism dump: give either --scene DIR --ts TS or --rgb PNG [--depth PNG] --pincam FILE\n";
    return kUsage;
  }
  if (!o.list && (o.tensors.empty() || o.out.empty())) {
    err << "mmism dump: give --tensor NAME... and --out DIR (or --list for the names)\n";
    return kUsage;
  }
  const std::vector<std::string> names = dump_names();
  for (const auto& name : o.tensors)
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      err << "mmism dump: unknown tensor '" << name << "'" << did_you_mean(close_matches(name, names))
          << "\n(`mmism dump --weights FILE --list` prints every name with its shape)\n";
      return kUsage;
    }
  std::shared_ptr<const Model> model;
  Options mo;
  mo.threads = o.threads;
  try {
    model = Model::load(o.weights, mo);
  } catch (const std::exception& e) {
    err << "mmism dump: " << e.what() << "\n";
    return kUsage;
  }
  Tasks tasks = model->available_tasks();
  try {
    if (!o.tasks.empty()) tasks = Tasks::parse(o.tasks);
  } catch (const std::exception& e) {
    err << "mmism dump: --tasks: " << e.what() << "\n";
    return kUsage;
  }

  const int W = model->input_width(), H = model->input_height();
  io::LoadedFrame f;
  std::vector<float> points;
  int point_rows = 0;
  try {
    f = blank ? blank_frame(W, H) : from_scene ? frame_from_scene(o, W, H) : frame_from_files(o, W, H);
    if (!o.points.empty()) {
      NpyArray a = read_npy(o.points);
      if (a.shape.size() != 2 || a.shape[0] < 1 || a.shape[1] < 3)
        throw std::runtime_error(o.points + ": expected an (N, 3+d) array, got " + shape_str(a.shape));
      if (a.shape[1] != 3 + model->point_feature_dim())
        throw std::runtime_error(o.points + ": rows have " + std::to_string(a.shape[1]) +
                                 " values, the model wants 3 + " +
                                 std::to_string(model->point_feature_dim()));
      points = a.to_float();
      point_rows = int(a.shape[0]);
    }
  } catch (const std::exception& e) {
    err << "mmism dump: " << e.what() << "\n";
    return kUsage;
  }

  Frame fr;
  fr.rgb = f.rgb.data();
  fr.width = f.width;
  fr.height = f.height;
  std::vector<float> grid;
  if (!f.depth.empty()) {
    fr.depth = f.depth.data();
  } else {
    grid.assign(size_t(H / 4) * (W / 4), 0.f);
    fr.sparse_grid = grid.data();
  }
  fr.fx = f.fx, fr.fy = f.fy, fr.cx = f.cx, fr.cy = f.cy;
  fr.has_pose = f.pose.valid;
  fr.pose = f.pose.cam_to_world;
  if (!points.empty()) {
    fr.points = points.data();
    fr.num_points = point_rows;
  }

  auto state = model->new_state();
  try {
    model->run(fr, tasks, *state);
  } catch (const std::exception& e) {
    err << "mmism dump: " << e.what() << "\n";
    return kUsage;
  }
  std::vector<float> data;
  std::vector<int64_t> shape;
  if (o.list) {
    for (const auto& name : names) {
      out << name << " ";
      if (state->tensor(name, data, shape))
        out << shape_str(shape) << "\n";
      else
        out << "(not computed for tasks " << tasks.str() << " on this frame)\n";
    }
    return kOk;
  }
  try {
    io::make_dirs(o.out);
  } catch (const std::exception& e) {
    err << "mmism dump: " << e.what() << "\n";
    return kUsage;
  }
  std::vector<std::string> missing;
  for (const auto& name : o.tensors) {
    if (!state->tensor(name, data, shape)) {
      missing.push_back(name);
      continue;
    }
    const std::string path = o.out + "/" + name + ".npy";
    try {
      if (is_index_tensor(name)) {
        std::vector<int32_t> ints(data.size());
        for (size_t i = 0; i < data.size(); ++i) ints[i] = int32_t(std::lround(data[i]));
        write_npy(path, ints.data(), shape);
      } else {
        write_npy(path, data.data(), shape);
      }
    } catch (const std::exception& e) {
      err << "mmism dump: " << e.what() << "\n";
      return kSomeFailed;
    }
    out << path << " " << shape_str(shape) << "\n";
  }
  if (!missing.empty()) {
    err << "mmism dump: not computed for tasks " << tasks.str() << ":";
    for (const auto& m : missing) err << " " << m;
    err << "\n";
    return kSomeFailed;
  }
  return kOk;
}

}  // namespace mmism::cli
