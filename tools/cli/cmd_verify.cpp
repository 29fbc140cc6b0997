// `mmism verify FILE`: runs the self-test vector that `tools/export.py --selftest` stores in the
// weights file (selftest.rgb / .sparse / .K / .pose and reference outputs selftest.<dump name>,
// made by the PyTorch reference) and compares every stored output with the bounds of
// docs/model.md §10:
//   stage tensors        max|ref - ours| <= 1e-4 * max(1, max|ref|)
//   head_depth.depth     max |ref - ours| / |ref| <= 1e-3
//   head_seg.labels      equal on >= 99.9% of pixels
//   head_pose.detections one-to-one: score +-1e-4, box and joints +-0.05 px at output scale
//                        (unmatched only at ties: the top-K boundary or 3x3 NMS, within 1e-4)
//   *_inds               identical
//   det.boxes            one-to-one: same class, score +-1e-4, oriented 3D IoU >= 0.99
// The frame is run twice (the reference feeds it as previous and current frame to the
// ego-motion head). The first run checks det.points (the model's own sampling); the second
// feeds the reference's det.points to the 3D branch, so the point-set stages compare exactly.
// Exit: 0 all pass, 1 something failed, 2 no self-test in the file (or an unusable file).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <set>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include <mmism/mmism.h>
#include "src/weights/weights_file.h"
#include "tools/cli/commands.h"

namespace mmism::cli {

namespace {

struct Check {
  std::string name, rule, detail;
  bool pass = false;
  Check(std::string n, std::string r, std::string d = "", bool p = false)
      : name(std::move(n)), rule(std::move(r)), detail(std::move(d)), pass(p) {}
};

struct Arr {
  std::vector<float> v;
  Shape shape;
};

// Bird's-eye polygon of an upright box (centre, size, heading).
std::vector<std::array<double, 2>> bev(const float* b) {
  const double c = std::cos(b[6]), s = std::sin(b[6]);
  std::vector<std::array<double, 2>> p;
  for (auto [sx, sy] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}}) {
    double x = sx * b[3] / 2, y = sy * b[4] / 2;
    p.push_back({b[0] + c * x - s * y, b[1] + s * x + c * y});
  }
  return p;
}

double polygon_area(const std::vector<std::array<double, 2>>& p) {
  double a = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const auto &u = p[i], &v = p[(i + 1) % p.size()];
    a += u[0] * v[1] - u[1] * v[0];
  }
  return std::fabs(a) / 2;
}

// Sutherland-Hodgman clipping of convex `subject` by convex counter-clockwise `clip`.
std::vector<std::array<double, 2>> clip_polygon(std::vector<std::array<double, 2>> subject,
                                                const std::vector<std::array<double, 2>>& clip) {
  for (size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const auto a = clip[i], b = clip[(i + 1) % clip.size()];
    auto side = [&](const std::array<double, 2>& p) {
      return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    };
    std::vector<std::array<double, 2>> out;
    for (size_t j = 0; j < subject.size(); ++j) {
      const auto p = subject[j], q = subject[(j + 1) % subject.size()];
      double sp = side(p), sq = side(q);
      if (sp >= 0) out.push_back(p);
      if ((sp >= 0) != (sq >= 0)) {
        double t = sp / (sp - sq);
        out.push_back({p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])});
      }
    }
    subject = out;
  }
  return subject;
}

double box_iou(const float* a, const float* b) {
  auto pa = bev(a), pb = bev(b);
  double inter_area = polygon_area(clip_polygon(pa, pb));
  double z0 = std::max(a[2] - a[5] / 2, b[2] - b[5] / 2), z1 = std::min(a[2] + a[5] / 2, b[2] + b[5] / 2);
  double inter = inter_area * std::max(0.0, z1 - z0);
  double va = double(a[3]) * a[4] * a[5], vb = double(b[3]) * b[4] * b[5];
  double uni = va + vb - inter;
  return uni > 0 ? inter / uni : 0;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

Check compare_plain(const std::string& name, const Arr& ref, const Arr& ours, double rel) {
  Check c{name, "max|d| <= " + fmt(rel) + "*max(1,max|ref|)"};
  double mref = 0, md = 0;
  for (size_t i = 0; i < ref.v.size(); ++i) {
    mref = std::max(mref, double(std::fabs(ref.v[i])));
    double d = std::fabs(double(ref.v[i]) - ours.v[i]);
    if (!(d <= md)) md = std::isnan(d) ? INFINITY : d;
  }
  double bound = rel * std::max(1.0, mref);
  c.pass = md <= bound;
  c.detail = "max|d| " + fmt(md) + " (bound " + fmt(bound) + ")";
  return c;
}

Check compare_depth(const std::string& name, const Arr& ref, const Arr& ours) {
  Check c{name, "max|d|/|ref| <= 1e-3"};
  double worst = 0;
  for (size_t i = 0; i < ref.v.size(); ++i) {
    double r = std::fabs(double(ref.v[i]) - ours.v[i]) / std::max(1e-12, double(std::fabs(ref.v[i])));
    if (!(r <= worst)) worst = std::isnan(r) ? INFINITY : r;
  }
  c.pass = worst <= 1e-3;
  c.detail = "max rel " + fmt(worst);
  return c;
}

Check compare_labels(const std::string& name, const Arr& ref, const Arr& ours) {
  Check c{name, "equal on >= 99.9%"};
  size_t same = 0;
  for (size_t i = 0; i < ref.v.size(); ++i) same += std::lround(ref.v[i]) == std::lround(ours.v[i]);
  double frac = ref.v.empty() ? 1.0 : double(same) / ref.v.size();
  c.pass = frac >= 0.999;
  c.detail = fmt(100 * frac) + "% equal";
  return c;
}

Check compare_exact(const std::string& name, const Arr& ref, const Arr& ours) {
  Check c{name, "identical"};
  size_t diff = 0;
  for (size_t i = 0; i < ref.v.size(); ++i) diff += std::lround(ref.v[i]) != std::lround(ours.v[i]);
  c.pass = diff == 0;
  c.detail = std::to_string(diff) + " of " + std::to_string(ref.v.size()) + " differ";
  return c;
}

// Rows of `width` values; score at column `score_col`. A reference row must find a partner
// unless its score is within `score_tol` of the lowest reference score (top-K boundary ties:
// which of two equal-within-tolerance candidates makes the cut is not defined).
// `excused(is_ref, row)` may excuse an unmatched row for a reason of its own (pose: NMS ties).
template <class Match>
Check match_rows(const std::string& name, const std::string& rule, const Arr& ref, const Arr& ours,
                 int width, int score_col, double score_tol, bool boundary_ties, Match&& matches,
                 const std::function<bool(bool, const float*)>& excused = {}) {
  Check c{name, rule};
  const size_t nr = ref.v.size() / width, no = ours.v.size() / width;
  double low = INFINITY;
  for (size_t i = 0; i < nr; ++i) low = std::min(low, double(ref.v[i * width + score_col]));
  std::vector<bool> used(no, false);
  int unmatched_ref = 0, unmatched_ours = 0;
  for (size_t i = 0; i < nr; ++i) {
    const float* r = &ref.v[i * width];
    long best = -1;
    for (size_t j = 0; j < no && best < 0; ++j)
      if (!used[j] && std::fabs(r[score_col] - ours.v[j * width + score_col]) <= score_tol &&
          matches(r, &ours.v[j * width]))
        best = long(j);
    if (best >= 0) used[best] = true;
    else if (!(boundary_ties && r[score_col] <= low + score_tol) && !(excused && excused(true, r)))
      ++unmatched_ref;
  }
  for (size_t j = 0; j < no; ++j)
    if (!used[j] && !(boundary_ties && ours.v[j * width + score_col] <= low + score_tol) &&
        !(excused && excused(false, &ours.v[j * width])))
      ++unmatched_ours;
  c.pass = unmatched_ref == 0 && unmatched_ours == 0 && (boundary_ties || nr == no);
  c.detail = std::to_string(nr) + " ref / " + std::to_string(no) + " ours, unmatched " +
             std::to_string(unmatched_ref) + " ref, " + std::to_string(unmatched_ours) + " ours";
  return c;
}

// The heat map and centre offsets one side decoded its detections from (output stride 4).
struct PoseMaps {
  Arr hm, reg;  // 1 x 1 x H x W raw logits, 1 x 2 x H x W
};

// Peak NMS keeps a cell whose sigmoid equals its 3x3 maximum, so two neighbouring cells whose
// scores differ by less than the score tolerance are a tie: which of them (or both, when the
// float sigmoid rounds them equal) survives is not defined by the bounds of §10, exactly like
// two candidates at the top-K boundary. A detection counts as such a tie when its cell (found
// from its score and centre: centre = cell + reg) has a neighbour within `tol` of its score.
bool nms_tie(const PoseMaps& m, const float* det, double tol) {
  if (m.hm.shape.size() != 4 || m.reg.shape.size() != 4) return false;
  const int H = int(m.hm.shape[2]), W = int(m.hm.shape[3]);
  if (m.reg.v.size() != size_t(2) * H * W || m.hm.v.size() != size_t(H) * W) return false;
  auto sig = [&](int y, int x) { return 1.0 / (1.0 + std::exp(-double(m.hm.v[size_t(y) * W + x]))); };
  const double cx = (double(det[0]) + det[2]) / 8, cy = (double(det[1]) + det[3]) / 8;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y) * W + x;
      if (std::fabs(sig(y, x) - det[4]) > tol || std::fabs(x + m.reg.v[i] - cx) > 0.01 ||
          std::fabs(y + m.reg.v[size_t(H) * W + i] - cy) > 0.01)
        continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int ny = y + dy, nx = x + dx;
          if ((dy || dx) && ny >= 0 && ny < H && nx >= 0 && nx < W && std::fabs(sig(ny, nx) - sig(y, x)) <= tol)
            return true;
        }
    }
  return false;
}

Check compare_pose(const std::string& name, const Arr& ref, const Arr& ours, float px_tol,
                   const PoseMaps& ref_maps, const PoseMaps& our_maps) {
  double worst = 0;
  auto m = [&](const float* r, const float* o) {
    double d = 0;
    for (int k = 0; k < 39; ++k)
      if (k != 4) d = std::max(d, double(std::fabs(r[k] - o[k])));
    if (d > px_tol) return false;
    worst = std::max(worst, d);
    return true;
  };
  int ties = 0;
  // Excused only when the other side has no detection at that centre at all (the cell lost
  // the tie there): a detection on both sides that differs in its joints is a real mismatch.
  auto centre_in = [&](const Arr& a, const float* row) {
    for (size_t j = 0; j + 40 <= a.v.size(); j += 40)
      if (std::fabs((a.v[j] + a.v[j + 2]) - (row[0] + row[2])) <= 2 * px_tol &&
          std::fabs((a.v[j + 1] + a.v[j + 3]) - (row[1] + row[3])) <= 2 * px_tol)
        return true;
    return false;
  };
  auto tie = [&](bool is_ref, const float* row) {
    const bool t = !centre_in(is_ref ? ours : ref, row) && nms_tie(is_ref ? ref_maps : our_maps, row, 1e-4);
    ties += t;
    return t;
  };
  Check c = match_rows(name, "one-to-one, score +-1e-4, coords +-" + fmt(px_tol) + " px", ref, ours, 40, 4,
                       1e-4, true, m, tie);
  c.detail += ", max coord d " + fmt(worst);
  if (ties) c.detail += ", " + std::to_string(ties) + " unmatched at NMS ties";
  return c;
}

Check compare_boxes(const std::string& name, const Arr& ref, const Arr& ours) {
  double worst = 1;
  auto m = [&](const float* r, const float* o) {
    if (std::lround(r[7]) != std::lround(o[7])) return false;
    double iou = box_iou(r, o);
    if (iou < 0.99) return false;
    worst = std::min(worst, iou);
    return true;
  };
  Check c = match_rows(name, "one-to-one, class, score +-1e-4, IoU >= 0.99", ref, ours, 9, 8, 1e-4, false, m);
  c.detail += ", min IoU " + fmt(worst);
  return c;
}

// Points inside each proposal: the C++ counter stops at det_min_points_in_box (all §8.9 needs)
// and skips proposals below the objectness threshold, so compare the decision it feeds —
// "at least det_min_points_in_box points" — for every proposal above the threshold.
Check compare_counts(const std::string& name, const Arr& ref, const Arr& ours, const Arr& scores,
                     const std::string& config) {
  Check c{name, "count >= det_min_points_in_box agrees where objectness > threshold"};
  auto cfg = nlohmann::json::parse(config);
  const int min_pts = cfg.value("det_min_points_in_box", 5);
  const double thr = cfg.value("det_objectness_threshold", 0.05);
  const size_t P = ref.v.size(), width = P ? scores.v.size() / P : 0;
  int differ = 0, considered = 0;
  for (size_t i = 0; i < P && width >= 2; ++i) {
    double a = scores.v[i * width], b = scores.v[i * width + 1];
    double obj = 1.0 / (1.0 + std::exp(a - b));  // softmax(ch 0:2)[1]
    if (!(obj > thr)) continue;
    ++considered;
    differ += (ref.v[i] >= min_pts) != (ours.v[i] >= min_pts);
  }
  c.pass = differ == 0;
  c.detail = std::to_string(differ) + " of " + std::to_string(considered) + " decisions differ";
  return c;
}

bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

}  // namespace

int cmd_verify(const std::string& path, int threads, std::ostream& out, std::ostream& err) {
  WeightsFile wf;
  std::shared_ptr<const Model> model;
  try {
    wf = WeightsFile::open(path);
  } catch (const std::exception& e) {
    err << "mmism verify: " << e.what() << "\n";
    return kUsage;
  }
  const char* inputs[] = {"selftest.rgb", "selftest.sparse", "selftest.K", "selftest.pose"};
  std::vector<std::string> absent;
  for (const char* n : inputs)
    if (!wf.has(n)) absent.push_back(n);
  std::vector<std::string> refs;
  for (const auto& n : wf.names())
    if (n.rfind("selftest.", 0) == 0 && std::find(std::begin(inputs), std::end(inputs), n) == std::end(inputs))
      refs.push_back(n.substr(9));
  if (!absent.empty() || refs.empty()) {
    err << "mmism verify: " << path << " has no self-test vector (";
    if (!absent.empty()) {
      err << "missing";
      for (const auto& a : absent) err << " " << a;
    } else {
      err << "no selftest.<output> tensors";
    }
    err << "): cannot check this file's outputs against the reference. Re-export it with one: "
           "tools/export CHECKPOINT --out FILE --selftest\n";
    return kUsage;
  }
  Options mo;
  mo.threads = threads;
  try {
    model = Model::load(path, mo);
  } catch (const std::exception& e) {
    err << "mmism verify: " << e.what() << "\n";
    return kUsage;
  }
  const int H = model->input_height(), W = model->input_width();
  std::vector<float> rgbf, sparse, K, pose;
  try {
    rgbf = wf.floats("selftest.rgb", {H, W, 3});
    sparse = wf.floats("selftest.sparse", {1, 2, H / 4, W / 4});
    K = wf.floats("selftest.K", {4});
    pose = wf.floats("selftest.pose", {4, 4});
  } catch (const std::exception& e) {
    err << "mmism verify: " << e.what() << "\n";
    return kUsage;
  }
  std::vector<uint8_t> rgb(rgbf.size());
  for (size_t i = 0; i < rgbf.size(); ++i) {
    if (!(rgbf[i] >= 0 && rgbf[i] <= 255) || rgbf[i] != std::round(rgbf[i])) {
      err << "mmism verify: selftest.rgb holds " << rgbf[i] << ", not a uint8 value\n";
      return kUsage;
    }
    rgb[i] = uint8_t(rgbf[i]);
  }
  Frame f;
  f.rgb = rgb.data();
  f.width = W;
  f.height = H;
  f.sparse_grid = sparse.data();  // channel 0; the model derives validity as depth > 0
  f.fx = K[0], f.fy = K[1], f.cx = K[2], f.cy = K[3];
  f.has_pose = true;
  for (int i = 0; i < 16; ++i) f.pose[i] = pose[i];

  const Tasks tasks = model->available_tasks();
  auto state = model->new_state();
  std::vector<Check> checks;
  auto ours_of = [&](const std::string& name, Arr& a) { return state->tensor(name, a.v, a.shape); };
  auto ref_of = [&](const std::string& name) {
    Arr a;
    const auto& e = wf.entry("selftest." + name);
    a.shape = e.shape;
    a.v = wf.floats("selftest." + name);
    return a;
  };
  auto compare = [&](const std::string& name) {
    Arr ref = ref_of(name), ours;
    if (!ours_of(name, ours)) {
      checks.push_back({name, "", "not produced by this build", false});
      return;
    }
    if (shape_numel(ref.shape) != shape_numel(ours.shape)) {
      checks.push_back({name, "", "shape " + shape_str(ours.shape) + " vs reference " + shape_str(ref.shape), false});
      return;
    }
    if (name == "head_depth.depth") checks.push_back(compare_depth(name, ref, ours));
    else if (name == "head_seg.labels") checks.push_back(compare_labels(name, ref, ours));
    else if (ends_with(name, "_inds")) checks.push_back(compare_exact(name, ref, ours));
    else if (name == "head_pose.detections") {
      PoseMaps rm, om;  // without the maps in the file, no tie can be shown
      if (wf.has("selftest.head_pose.hm") && wf.has("selftest.head_pose.reg"))
        rm = {ref_of("head_pose.hm"), ref_of("head_pose.reg")};
      ours_of("head_pose.hm", om.hm);
      ours_of("head_pose.reg", om.reg);
      checks.push_back(compare_pose(name, ref, ours, 0.05f * 4, rm, om));
    }
    else if (name == "det.boxes") checks.push_back(compare_boxes(name, ref, ours));
    else if (name == "det.proposal_counts" && wf.has("selftest.pnet.scores"))
      checks.push_back(compare_counts(name, ref, ours, ref_of("pnet.scores"), model->config_json()));
    else checks.push_back(compare_plain(name, ref, ours, 1e-4));
  };
  try {
    // Run 1: the model's own point sampling.
    model->run(f, tasks, *state);
    bool has_points = std::find(refs.begin(), refs.end(), "det.points") != refs.end();
    if (has_points) compare("det.points");
    // Run 2: the same frame again (ego-motion's second frame), reference points in.
    std::vector<float> pts;
    if (has_points && tasks.has(Task::Det)) {
      Arr p = ref_of("det.points");
      pts = p.v;
      f.points = pts.data();
      f.num_points = p.shape.empty() ? 0 : int(p.shape[0]);
    }
    model->run(f, tasks, *state);
    for (const auto& n : refs)
      if (n != "det.points") compare(n);
  } catch (const std::exception& e) {
    err << "mmism verify: " << e.what() << "\n";
    return kSomeFailed;
  }
  int failed = 0;
  for (const auto& c : checks) {
    failed += !c.pass;
    char line[512];
    std::snprintf(line, sizeof line, "%-4s %-32s %s%s%s\n", c.pass ? "ok" : "FAIL", c.name.c_str(),
                  c.detail.c_str(), c.rule.empty() ? "" : "   [", c.rule.empty() ? "" : (c.rule + "]").c_str());
    out << line;
  }
  out << "mmism verify: " << path << ": " << (checks.size() - failed) << "/" << checks.size()
      << " self-test tensors within bounds (tasks " << tasks.str() << ")\n";
  return failed ? kSomeFailed : kOk;
}

}  // namespace mmism::cli
