#include "src/eval/evaluate.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "src/eval/frame_gt.h"
#include "src/eval/keypoint_files.h"
#include "src/eval/label_metrics.h"
#include "src/io/file_probe.h"
#include "src/io/scene.h"

namespace mmism::eval {
namespace fs = std::filesystem;
namespace {

// Nearest neighbour with pixel-centre alignment, for a prediction of another size than the GT.
template <class T>
std::vector<T> resize_nearest(const std::vector<T>& src, int sw, int sh, int dw, int dh) {
  if (sw == dw && sh == dh) return src;
  std::vector<T> out(static_cast<size_t>(dw) * dh);
  for (int y = 0; y < dh; ++y) {
    const int sy = std::min(sh - 1, static_cast<int>(std::floor((y + 0.5) * sh / dh)));
    for (int x = 0; x < dw; ++x) {
      const int sx = std::min(sw - 1, static_cast<int>(std::floor((x + 0.5) * sw / dw)));
      out[static_cast<size_t>(y) * dw + x] = src[static_cast<size_t>(sy) * sw + sx];
    }
  }
  return out;
}

std::vector<float> mm_to_m(const std::vector<uint16_t>& mm) {
  std::vector<float> m(mm.size());
  for (size_t i = 0; i < mm.size(); ++i) m[i] = static_cast<float>(mm[i]) / 1000.0f;
  return m;
}

bool known_class(const std::string& label) {
  const auto& c = arkitscenes_classes();
  return std::find(c.begin(), c.end(), label) != c.end();
}


// The scene's people against PRED/<id>/poses.json, when the scene has person_keypoints.json.
void score_poses(const io::Scene& scene, const fs::path& pscene, EvalReport* rep,
                 std::vector<KeypointGt>* gts, std::vector<KeypointDet>* dets) {
  const fs::path gt_path = fs::path(scene.frames_dir) / "person_keypoints.json";
  if (!io::regular_file_at(gt_path)) return;
  ++rep->pose_gt_scenes;
  std::vector<std::string> images;
  try {
    const auto g = read_coco_keypoints(gt_path.string(), &images);
    gts->insert(gts->end(), g.begin(), g.end());
  } catch (const std::exception& e) {
    rep->errors.push_back(e.what());
    return;
  }
  const fs::path pred_path = pscene / "poses.json";
  if (!io::regular_file_at(pred_path)) {
    ++rep->pose_missing;
    return;
  }
  try {
    std::sort(images.begin(), images.end());
    for (auto& d : read_keypoint_results(pred_path.string()))
      if (std::binary_search(images.begin(), images.end(), d.image)) dets->push_back(d);
    ++rep->pose_scenes;
  } catch (const std::exception& e) {
    rep->errors.push_back(e.what());
  }
}

// PRED/<id>/egomotion.traj against the scene's trajectory, over consecutive frames with both.
void score_egomotion(const io::Scene& scene, const fs::path& pscene, const io::Trajectory& gt,
                     EvalReport* rep) {
  if (gt.empty()) return;
  const fs::path pred_path = pscene / "egomotion.traj";
  if (!io::regular_file_at(pred_path)) {
    ++rep->ego_missing;
    return;
  }
  try {
    const io::Trajectory pred = io::Trajectory::load(pred_path.string());
    ++rep->ego_scenes;
    bool have_prev = false;
    io::Pose g_prev, p_prev;
    for (const auto& f : scene.frames) {
      const io::Pose g = gt.lookup(f.time), p = pred.lookup(f.time);
      if (!g.valid || !p.valid) {
        have_prev = false;
        continue;
      }
      if (have_prev) rep->rpe.add(g_prev.cam_to_world, g.cam_to_world, p_prev.cam_to_world, p.cam_to_world);
      g_prev = g;
      p_prev = p;
      have_prev = true;
    }
  } catch (const std::exception& e) {
    rep->errors.push_back(e.what());
  }
}

}  // namespace

EvalReport evaluate(const std::string& pred_dir, const std::string& gt_scene_or_root,
                    const EvalOptions& opt) {
  EvalReport rep;
  rep.pred_dir = pred_dir;
  rep.gt = gt_scene_or_root;
  if (pred_dir.empty() || !io::folder_at(pred_dir))
    throw io::SceneError(pred_dir + ": prediction folder does not exist or is not a folder");
  const std::vector<io::Scene> scenes = io::find_scenes(gt_scene_or_root);  // throws SceneError
  int with_pred = 0;
  for (const auto& s : scenes) with_pred += io::folder_at(fs::path(pred_dir) / s.video_id);
  if (with_pred == 0) {
    std::string ids;
    for (size_t i = 0; i < scenes.size() && i < 5; ++i) ids += (i ? ", " : "") + scenes[i].video_id;
    throw io::SceneError(pred_dir + ": holds no prediction folder for any ground-truth scene (" +
                         ids + (scenes.size() > 5 ? ", ..." : "") + ")");
  }

  DepthAccumulator depth_acc, baseline_same, baseline_all;
  std::vector<KeypointGt> pose_gts;
  std::vector<KeypointDet> pose_dets;
  rep.baseline = opt.baseline;
  LabelAccumulator label_acc(150);
  std::vector<ScoredBox> dets, gts;
  rep.scenes = static_cast<int>(scenes.size());

  for (const auto& scene : scenes) {
    const fs::path pscene = fs::path(pred_dir) / scene.video_id;
    if (!io::folder_at(pscene)) ++rep.scenes_without_predictions;

    io::Trajectory traj;
    if (!scene.traj_path.empty()) {
      try {
        traj = io::Trajectory::load(scene.traj_path);
      } catch (const std::exception& e) {
        rep.errors.push_back(e.what());
      }
    }
    std::vector<io::GtBox> scene_boxes;
    bool boxes_ok = true;
    try {
      for (auto& b : io::read_annotation(scene.annotation_path))
        if (known_class(b.label)) scene_boxes.push_back(b);
    } catch (const std::exception& e) {
      rep.errors.push_back(e.what());
      boxes_ok = false;
    }

    for (const auto& f : scene.frames) {
      ++rep.frames;
      const std::string image_id = scene.video_id + "_" + f.ts;
      const std::string name = image_id;

      // Ground-truth depth (used by the depth metric and the per-frame box rule): the exact
      // gt_depth/ where the scene has it, else the LiDAR map.
      io::DepthMM gt;
      bool gt_ok = false;
      const std::string lidar_path = io::frame_path(scene, f, "lowres_depth", ".png");
      const std::string exact_path = io::frame_path(scene, f, "gt_depth", ".png");
      const bool exact = io::regular_file_at(exact_path);
      const std::string gt_depth_path = exact ? exact_path : lidar_path;
      if (io::regular_file_at(gt_depth_path)) {
        try {
          gt = io::read_depth_png_mm(gt_depth_path);
          gt_ok = true;
        } catch (const std::exception& e) {
          rep.errors.push_back(e.what());
        }
      } else {
        ++rep.depth_gt_missing;
      }
      const std::vector<float> gt_m = gt_ok ? mm_to_m(gt.mm) : std::vector<float>();

      // The baseline: the sparse grid of the LiDAR map, upsampled to the ground truth's size.
      std::vector<float> baseline_m;
      if (gt_ok && opt.baseline != DepthBaseline::kNone) {
        try {
          const io::DepthMM lidar = exact ? io::read_depth_png_mm(lidar_path) : gt;
          const std::vector<float> lidar_m = mm_to_m(lidar.mm);
          baseline_m = upsample_sparse(sparse_grid(lidar_m.data(), lidar.width, lidar.height), gt.width,
                                       gt.height, opt.baseline);
          baseline_all.add(baseline_m.data(), gt_m.data(), gt_m.size());
        } catch (const std::exception& e) {
          rep.errors.push_back(e.what());
        }
      }

      // Depth.
      if (gt_ok) {
        const fs::path p = pscene / "depth" / (name + ".png");
        if (!io::regular_file_at(p)) {
          ++rep.depth_missing;
        } else {
          try {
            const io::DepthMM pred = io::read_depth_png_mm(p.string());
            const std::vector<float> pred_m =
                mm_to_m(resize_nearest(pred.mm, pred.width, pred.height, gt.width, gt.height));
            depth_acc.add(pred_m.data(), gt_m.data(), gt_m.size());
            ++rep.depth_frames;
            rep.depth_gt_exact += exact;
            if (!baseline_m.empty()) {
              baseline_same.add(baseline_m.data(), gt_m.data(), gt_m.size());
              ++rep.baseline_frames;
            }
          } catch (const std::exception& e) {
            rep.errors.push_back(e.what());
          }
        }
      }

      // 3D boxes: only frames with a pose, GT depth and intrinsics have ground truth.
      bool posed = false;
      FrameCamera cam;
      if (gt_ok && boxes_ok) {
        try {
          const io::Pose pose = traj.lookup(f.time);
          if (pose.valid) {
            const io::Intrinsics k = io::read_pincam(scene, f);
            const double sx = static_cast<double>(gt.width) / k.width;
            const double sy = static_cast<double>(gt.height) / k.height;
            cam.width = gt.width;
            cam.height = gt.height;
            cam.fx = k.fx * sx;
            cam.fy = k.fy * sy;
            cam.cx = (k.cx + 0.5) * sx - 0.5;  // same pixel-centre rule as io::load_frame
            cam.cy = (k.cy + 0.5) * sy - 0.5;
            cam.cam_to_world = pose.cam_to_world;
            posed = true;
          }
        } catch (const std::exception& e) {
          rep.errors.push_back(e.what());
        }
      }
      if (!posed) {
        ++rep.det_frames_no_pose;
      } else {
        for (int i : boxes_in_frame(gt_m.data(), cam, scene_boxes, opt.min_points, opt.stride))
          gts.push_back({image_id, 1.0f, scene_boxes[i]});
        const fs::path p = pscene / "boxes" / (name + ".json");
        if (!io::regular_file_at(p)) {
          ++rep.det_missing;
        } else {
          try {
            std::vector<float> scores;
            const std::vector<io::GtBox> boxes = io::read_boxes_json(p.string(), &scores);
            for (size_t i = 0; i < boxes.size(); ++i)
              if (known_class(boxes[i].label)) dets.push_back({image_id, scores[i], boxes[i]});
            ++rep.det_frames;
          } catch (const std::exception& e) {
            rep.errors.push_back(e.what());
          }
        }
      }

      // Labels against the teacher, where the scene has them.
      const std::string teacher = io::frame_path(scene, f, "seg_teacher", ".png");
      if (io::regular_file_at(teacher)) {
        ++rep.seg_gt_frames;
        const fs::path p = pscene / "seg" / (name + ".png");
        if (!io::regular_file_at(p)) {
          ++rep.seg_missing;
        } else {
          try {
            const io::Gray8 g = io::read_gray8_png(teacher);
            try {
              const io::Gray8 pr = io::read_gray8_png(p.string());
              const auto pred = resize_nearest(pr.data, pr.width, pr.height, g.width, g.height);
              label_acc.add(pred.data(), g.data.data(), g.data.size());
              ++rep.seg_frames;
            } catch (const std::exception& e) {
              rep.errors.push_back(e.what());
            }
          } catch (const std::exception& e) {
            rep.errors.push_back(e.what());
          }
        }
      }
    }
    score_poses(scene, pscene, &rep, &pose_gts, &pose_dets);
    score_egomotion(scene, pscene, traj, &rep);
  }

  rep.depth = depth_acc.result();
  rep.baseline_depth = rep.depth_frames > 0 ? baseline_same.result() : baseline_all.result();
  if (rep.depth_frames == 0) rep.baseline_frames = rep.frames - rep.depth_gt_missing;
  rep.pose = evaluate_keypoints(pose_gts, pose_dets);
  rep.det = evaluate_detections(dets, gts, arkitscenes_classes(), opt.iou_threshold);
  rep.seg_pixels = label_acc.pixels();
  rep.seg_accuracy = label_acc.accuracy();
  rep.seg_miou = label_acc.miou();
  return rep;
}

namespace {
std::string num(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
std::string pad(const std::string& s, size_t w, bool right = false) {
  if (s.size() >= w) return s;
  return right ? std::string(w - s.size(), ' ') + s : s + std::string(w - s.size(), ' ');
}
}  // namespace

std::string format_report(const EvalReport& r) {
  std::ostringstream o;
  o << "mmism eval  pred " << r.pred_dir << "  gt " << r.gt << "\n";
  o << "scenes " << r.scenes << ", frames " << r.frames;
  if (r.scenes_without_predictions) o << " (" << r.scenes_without_predictions << " scenes without predictions)";
  o << "\n\n";
  const int depth_gt = r.frames - r.depth_gt_missing;
  o << pad("depth", 10) << "frames " << r.depth_frames << "/" << depth_gt << "   ";
  if (r.has_depth())
    o << "AbsRel " << num(r.depth.abs_rel) << "   RMS " << num(r.depth.rms) << " m   d<1.25 "
      << num(r.depth.delta1) << "   (" << r.depth.pixels << " px)\n";
  else
    o << "no depth predictions\n";
  if (r.depth_frames > 0)
    o << pad("", 10) << "ground truth: gt_depth/ in " << r.depth_gt_exact << " frames, lowres_depth in "
      << r.depth_frames - r.depth_gt_exact << "\n";
  if (r.baseline != DepthBaseline::kNone && r.baseline_depth.pixels > 0)
    o << pad("", 10) << "baseline " << depth_baseline_name(r.baseline) << " (64x48 LiDAR grid upsampled, "
      << r.baseline_frames << " frames" << (r.has_depth() ? ", same pixels" : "") << ")\n"
      << pad("", 10) << "frames " << r.baseline_frames << "/" << depth_gt << "   AbsRel "
      << num(r.baseline_depth.abs_rel) << "   RMS " << num(r.baseline_depth.rms) << " m   d<1.25 "
      << num(r.baseline_depth.delta1) << "   (" << r.baseline_depth.pixels << " px)\n";
  const int posed = r.frames - r.det_frames_no_pose;
  o << pad("3D boxes", 10) << "frames " << r.det_frames << "/" << posed << " posed";
  if (r.det_frames_no_pose) o << " (" << r.det_frames_no_pose << " without pose/GT left out)";
  o << "   ";
  if (r.has_det()) {
    o << "mAP@0.25 " << num(r.det.map) << " over " << r.det.classes_with_gt << " classes\n";
    o << "  " << pad("class", 14) << pad("GT", 6, true) << pad("det", 7, true) << pad("TP", 6, true)
      << pad("recall", 9, true) << pad("AP", 9, true) << "\n";
    for (size_t i = 0; i < r.det.classes.size(); ++i) {
      const ApResult& a = r.det.per_class[i];
      if (a.npos == 0 && a.ndet == 0) continue;
      o << "  " << pad(r.det.classes[i], 14) << pad(std::to_string(a.npos), 6, true)
        << pad(std::to_string(a.ndet), 7, true) << pad(std::to_string(a.tp), 6, true)
        << pad(a.npos ? num(a.recall, 3) : "-", 9, true) << pad(a.npos ? num(a.ap) : "-", 9, true)
        << "\n";
    }
  } else {
    o << "no box predictions\n";
  }
  o << pad("labels", 10) << "frames " << r.seg_frames << "/" << r.seg_gt_frames << "   ";
  if (r.has_seg())
    o << "pixel accuracy " << num(r.seg_accuracy) << "   mIoU " << num(r.seg_miou) << "\n";
  else
    o << (r.seg_gt_frames ? "no label predictions\n" : "no teacher labels in the ground truth\n");
  o << pad("poses", 10) << "scenes " << r.pose_scenes << "/" << r.pose_gt_scenes << "   ";
  if (r.has_pose())
    o << "OKS AP " << num(r.pose.ap) << "   AP@0.5 " << num(r.pose.ap50) << "   AP@0.75 " << num(r.pose.ap75)
      << "   (" << r.pose.gts << " people, " << r.pose.dets << " detections)\n";
  else
    o << (r.pose_gt_scenes == 0 ? "no person_keypoints.json in the ground truth\n"
          : r.pose_scenes == 0  ? "no pose predictions\n"
                                : "no labelled people in the ground truth\n");
  o << pad("ego", 10) << "scenes " << r.ego_scenes << "   ";
  if (r.has_ego())
    o << "RPE " << num(r.rpe.mean_trans()) << " m  " << num(r.rpe.mean_rot_deg(), 3) << " deg per frame pair ("
      << r.rpe.pairs << " pairs)\n"
      << pad("", 10) << "identity  RPE " << num(r.rpe.identity_trans()) << " m  "
      << num(r.rpe.identity_rot_deg(), 3) << " deg per frame pair (baseline: no motion)\n";
  else
    o << "no ego-motion predictions\n";
  o << "\nmissing prediction files: depth " << r.depth_missing << ", boxes " << r.det_missing
    << ", seg " << r.seg_missing << ", poses " << r.pose_missing << ", egomotion " << r.ego_missing << "\n";
  if (!r.errors.empty()) {
    o << "unreadable files: " << r.errors.size() << "\n";
    for (size_t i = 0; i < r.errors.size() && i < 20; ++i) o << "  " << r.errors[i] << "\n";
    if (r.errors.size() > 20) o << "  ...\n";
  }
  return o.str();
}

namespace {

using json = nlohmann::ordered_json;  // keys in the order written (classes in 3DOD order)

// A metric, or null where nothing was measured (no frames, no ground truth).
json metric(bool measured, double v) { return measured ? json(v) : json(nullptr); }

void put_depth_metrics(const DepthMetrics& m, bool measured, json& o) {
  o["pixels"] = m.pixels;
  o["abs_rel"] = metric(measured, m.abs_rel);
  o["rms"] = metric(measured, m.rms);
  o["delta1"] = metric(measured, m.delta1);
}

}  // namespace

std::string report_json(const EvalReport& r) {
  json j;
  j["pred"] = r.pred_dir;
  j["gt"] = r.gt;
  j["scenes"] = r.scenes;
  j["frames"] = r.frames;
  j["scenes_without_predictions"] = r.scenes_without_predictions;
  json d;
  d["frames"] = r.depth_frames;
  d["missing"] = r.depth_missing;
  d["gt_missing"] = r.depth_gt_missing;
  put_depth_metrics(r.depth, r.has_depth(), d);
  d["gt_depth_frames"] = r.depth_gt_exact;
  if (r.baseline != DepthBaseline::kNone) {
    json bl;
    bl["name"] = depth_baseline_name(r.baseline);
    bl["frames"] = r.baseline_frames;
    put_depth_metrics(r.baseline_depth, r.baseline_depth.pixels > 0, bl);
    d["baseline"] = bl;
  }
  j["depth"] = d;
  json b;
  b["frames"] = r.det_frames;
  b["missing"] = r.det_missing;
  b["frames_left_out"] = r.det_frames_no_pose;
  b["iou_threshold"] = 0.25;
  b["mAP"] = metric(r.has_det(), r.det.map);
  b["classes_with_gt"] = r.det.classes_with_gt;
  json per = json::object();
  for (size_t i = 0; i < r.det.classes.size(); ++i) {
    const ApResult& a = r.det.per_class[i];
    json c;
    c["npos"] = a.npos;
    c["ndet"] = a.ndet;
    c["tp"] = a.tp;
    c["recall"] = metric(a.npos > 0, a.recall);
    c["precision"] = metric(a.ndet > 0, a.precision);
    c["ap"] = metric(a.npos > 0 && r.has_det(), a.ap);
    per[r.det.classes[i]] = c;
  }
  b["classes"] = per;
  j["boxes"] = b;
  json s;
  s["gt_frames"] = r.seg_gt_frames;
  s["frames"] = r.seg_frames;
  s["missing"] = r.seg_missing;
  s["pixels"] = r.seg_pixels;
  s["accuracy"] = metric(r.has_seg(), r.seg_accuracy);
  s["miou"] = metric(r.has_seg(), r.seg_miou);
  j["seg"] = s;
  json p;
  p["gt_scenes"] = r.pose_gt_scenes;
  p["scenes"] = r.pose_scenes;
  p["missing"] = r.pose_missing;
  p["people"] = r.pose.gts;
  p["detections"] = r.pose.dets;
  p["ap"] = metric(r.has_pose(), r.pose.ap);
  p["ap50"] = metric(r.has_pose(), r.pose.ap50);
  p["ap75"] = metric(r.has_pose(), r.pose.ap75);
  j["poses"] = p;
  json e;
  e["scenes"] = r.ego_scenes;
  e["missing"] = r.ego_missing;
  e["pairs"] = r.rpe.pairs;
  e["rpe_trans_m"] = metric(r.has_ego(), r.rpe.mean_trans());
  e["rpe_rot_deg"] = metric(r.has_ego(), r.rpe.mean_rot_deg());
  e["identity_trans_m"] = metric(r.has_ego(), r.rpe.identity_trans());
  e["identity_rot_deg"] = metric(r.has_ego(), r.rpe.identity_rot_deg());
  j["egomotion"] = e;
  j["errors"] = r.errors;
  return j.dump(2) + "\n";
}

}  // namespace mmism::eval
