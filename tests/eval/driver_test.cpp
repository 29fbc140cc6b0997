// The evaluation driver and the `mmism eval` / `mmism synth` commands on synthetic scenes with
// predictions made from the ground truth (perfect, degraded, missing, corrupt).
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "src/eval/evaluate.h"
#include "src/eval/frame_gt.h"
#include "src/io/scene.h"
#include "src/io/synth.h"
#include "tests/common/text_file.h"
#include "tools/cli/commands.h"

namespace fs = std::filesystem;
using namespace mmism;

namespace {

fs::path g_root;

using mmism::test::read_text;
using mmism::test::write_text;

// Per-frame GT boxes of one frame by the rule under test (used to write "perfect" predictions).
std::vector<io::GtBox> frame_boxes(const io::Scene& s, const io::FrameRef& f, const io::Trajectory& traj,
                                   const std::vector<io::GtBox>& boxes) {
  const io::Pose pose = traj.lookup(f.time);
  if (!pose.valid) return {};
  const io::DepthMM d = io::read_depth_png_mm(io::frame_path(s, f, "gt_depth", ".png"));
  std::vector<float> m(d.mm.size());
  for (size_t i = 0; i < m.size(); ++i) m[i] = d.mm[i] / 1000.0f;
  const io::Intrinsics k = io::read_pincam(s, f);
  eval::FrameCamera cam;
  cam.width = d.width;
  cam.height = d.height;
  cam.fx = k.fx;
  cam.fy = k.fy;
  cam.cx = k.cx;
  cam.cy = k.cy;
  cam.cam_to_world = pose.cam_to_world;
  std::vector<io::GtBox> out;
  for (int i : eval::boxes_in_frame(m.data(), cam, boxes)) out.push_back(boxes[i]);
  return out;
}

std::string boxes_json(const std::string& image_id, const std::vector<io::GtBox>& boxes, float score) {
  nlohmann::json data = nlohmann::json::array();
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& b = boxes[i];
    data.push_back({{"uid", std::to_string(i)},
                    {"label", b.label},
                    {"score", score},
                    {"segments",
                     {{"obbAligned",
                       {{"centroid", b.centroid}, {"axesLengths", b.lengths}, {"normalizedAxes", b.axes}}}}}});
  }
  return nlohmann::json({{"image_id", image_id}, {"data", data}}).dump();
}

// COCO keypoint results equal to the ground-truth people with keypoints (score 1).
std::string poses_json(const fs::path& person_keypoints) {
  const auto coco = nlohmann::json::parse(read_text(person_keypoints));
  std::map<int, std::string> key_of;
  for (const auto& im : coco["images"])
    key_of[im["id"].get<int>()] = fs::path(im["file_name"].get<std::string>()).stem().string();
  nlohmann::json out = nlohmann::json::array();
  for (const auto& a : coco["annotations"])
    if (a["num_keypoints"] != 0)  // a detection of a person without keypoints would be an FP
      out.push_back({{"image_id", key_of.at(a["image_id"].get<int>())}, {"category_id", 1},
                   {"bbox", a["bbox"]}, {"keypoints", a["keypoints"]}, {"score", 1.0}});
  return out.dump();
}

// Predictions equal to the ground truth: depth = gt_depth, seg = teacher, boxes = per-frame GT,
// poses = the COCO ground truth, ego-motion = the input trajectory.
void write_perfect_predictions(const fs::path& gt, const fs::path& pred) {
  fs::remove_all(pred);
  for (const auto& s : io::find_scenes(gt.string())) {
    const fs::path ps = pred / s.video_id;
    for (const char* sub : {"depth", "seg", "boxes"}) fs::create_directories(ps / sub);
    const auto boxes = io::read_annotation(s.annotation_path);
    const auto traj = io::Trajectory::load(s.traj_path);
    for (const auto& f : s.frames) {
      const std::string name = s.video_id + "_" + f.ts;
      fs::copy_file(io::frame_path(s, f, "gt_depth", ".png"), ps / "depth" / (name + ".png"));
      fs::copy_file(io::frame_path(s, f, "seg_teacher", ".png"), ps / "seg" / (name + ".png"));
      write_text(ps / "boxes" / (name + ".json"), boxes_json(name, frame_boxes(s, f, traj, boxes), 0.9f));
    }
    write_text(ps / "poses.json", poses_json(fs::path(s.frames_dir) / "person_keypoints.json"));
    fs::copy_file(s.traj_path, ps / "egomotion.traj");
  }
}

class Env : public ::testing::Environment {
 public:
  void SetUp() override {
    g_root = fs::temp_directory_path() / ("mmism_eval_driver_" + std::to_string(::getpid()));
    fs::remove_all(g_root);
    io::SynthOptions o;
    o.scenes = 2;
    o.frames = 6;
    o.seed = 5;
    o.min_people = 2;  // people for the pose metric
    io::write_synthetic_scenes((g_root / "gt").string(), o);
    write_perfect_predictions(g_root / "gt", g_root / "perfect");
  }
  void TearDown() override { fs::remove_all(g_root); }
};
const auto* g_env = ::testing::AddGlobalTestEnvironment(new Env);

io::SynthOptions synth_opt(int scenes, int frames, unsigned seed) {
  io::SynthOptions o;
  o.scenes = scenes;
  o.frames = frames;
  o.seed = seed;
  return o;
}

fs::path copy_dir(const fs::path& from, const std::string& name) {
  const fs::path to = g_root / name;
  fs::remove_all(to);
  fs::copy(from, to, fs::copy_options::recursive);
  return to;
}

}  // namespace

TEST(SynthGroundTruth, BoxesHoldMoreThanTwentyDepthPointsInFrames) {
  // default demo settings: 2 scenes x 10 frames, seeds 0 and 1
  for (unsigned seed : {0u, 1u}) {
    const fs::path dir = g_root / ("gt_seed" + std::to_string(seed));
    io::SynthOptions o;
    o.seed = seed;
    io::write_synthetic_scenes(dir.string(), o);
    for (const auto& s : io::find_scenes(dir.string())) {
      const auto boxes = io::read_annotation(s.annotation_path);
      const auto traj = io::Trajectory::load(s.traj_path);
      std::vector<int> seen(boxes.size(), 0);
      int pairs = 0;
      for (const auto& f : s.frames) {
        for (const auto& b : frame_boxes(s, f, traj, boxes)) {
          ++pairs;
          for (size_t i = 0; i < boxes.size(); ++i) seen[i] += boxes[i].centroid == b.centroid;
        }
      }
      int seen_boxes = 0;
      for (int n : seen) seen_boxes += n > 0;
      EXPECT_GE(pairs, 10) << s.video_id << " seed " << seed;
      EXPECT_GE(seen_boxes * 2, static_cast<int>(boxes.size())) << s.video_id << " seed " << seed;
    }
  }
}

TEST(Evaluate, PerfectPredictionsScorePerfectly) {
  const eval::EvalReport r = eval::evaluate((g_root / "perfect").string(), (g_root / "gt").string());
  EXPECT_TRUE(r.errors.empty()) << r.errors.at(0);
  EXPECT_EQ(r.scenes, 2);
  EXPECT_EQ(r.frames, 12);
  EXPECT_EQ(r.depth_frames, 12);
  EXPECT_EQ(r.det_frames, 12);
  EXPECT_EQ(r.seg_frames, 12);
  EXPECT_EQ(r.depth_missing + r.det_missing + r.seg_missing, 0);
  EXPECT_EQ(r.depth.abs_rel, 0.0);
  EXPECT_EQ(r.depth.rms, 0.0);
  EXPECT_EQ(r.depth.delta1, 1.0);
  EXPECT_GT(r.depth.pixels, 12 * 256 * 192 * 8 / 10);
  EXPECT_GE(r.det.classes_with_gt, 3);
  EXPECT_DOUBLE_EQ(r.det.map, 1.0);
  EXPECT_DOUBLE_EQ(r.seg_accuracy, 1.0);
  EXPECT_DOUBLE_EQ(r.seg_miou, 1.0);
  EXPECT_EQ(r.depth_gt_exact, 12);
  ASSERT_TRUE(r.has_pose());
  EXPECT_GE(r.pose.gts, 12);
  EXPECT_DOUBLE_EQ(r.pose.ap, 1.0);
  ASSERT_TRUE(r.has_ego());
  EXPECT_EQ(r.rpe.pairs, 10);
  EXPECT_NEAR(r.rpe.mean_trans(), 0.0, 1e-6);
  EXPECT_NEAR(r.rpe.mean_rot_deg(), 0.0, 1e-3);
  EXPECT_GT(r.rpe.identity_rot_deg(), 0.1);  // the camera does move

  std::ostringstream out, err;
  const fs::path json = g_root / "perfect.json";
  EXPECT_EQ(cli::cmd_eval((g_root / "perfect").string(), (g_root / "gt").string(), json.string(), "", out, err),
            cli::kOk)
      << err.str();
  EXPECT_NE(out.str().find("mAP@0.25 1.0000"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("AbsRel 0.0000"), std::string::npos) << out.str();
  const auto j = nlohmann::json::parse(read_text(json));
  EXPECT_EQ(j["boxes"]["mAP"].get<double>(), 1.0);
  EXPECT_EQ(j["depth"]["delta1"].get<double>(), 1.0);
  EXPECT_EQ(j["seg"]["accuracy"].get<double>(), 1.0);
  EXPECT_EQ(j["frames"].get<int>(), 12);
}

TEST(Evaluate, MissingPredictionFilesAreCountedNotFatal) {
  const fs::path pred = copy_dir(g_root / "perfect", "missing");
  // remove the box file of the frame with the most GT boxes: its GT stays, so recall drops
  const auto scenes = io::find_scenes((g_root / "gt").string());
  const io::Scene& s = scenes[0];
  std::string worst;
  size_t most = 0;
  for (const auto& f : s.frames) {
    const std::string name = s.video_id + "_" + f.ts;
    const auto j = nlohmann::json::parse(read_text(pred / s.video_id / "boxes" / (name + ".json")));
    if (j["data"].size() > most) {
      most = j["data"].size();
      worst = name;
    }
  }
  ASSERT_GT(most, 0u);
  fs::remove(pred / s.video_id / "boxes" / (worst + ".json"));
  fs::remove(pred / s.video_id / "depth" / (s.video_id + "_1000.000.png"));
  fs::remove(pred / s.video_id / "seg" / (s.video_id + "_1000.100.png"));
  const eval::EvalReport r = eval::evaluate(pred.string(), (g_root / "gt").string());
  EXPECT_TRUE(r.errors.empty());
  EXPECT_EQ(r.depth_missing, 1);
  EXPECT_EQ(r.det_missing, 1);
  EXPECT_EQ(r.seg_missing, 1);
  EXPECT_EQ(r.depth_frames, 11);
  EXPECT_EQ(r.det_frames, 11);
  EXPECT_LT(r.det.map, 1.0);
  EXPECT_GT(r.det.map, 0.0);
  int npos = 0, tp = 0;
  for (const auto& a : r.det.per_class) {
    npos += a.npos;
    tp += a.tp;
  }
  EXPECT_EQ(npos - tp, static_cast<int>(most));  // exactly the boxes of the missing file
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_eval(pred.string(), (g_root / "gt").string(), "", "", out, err), cli::kOk);
  EXPECT_NE(out.str().find("missing prediction files: depth 1, boxes 1, seg 1"), std::string::npos) << out.str();
}

TEST(Evaluate, FramesWithoutPoseAreLeftOutOfThe3dMetric) {
  const fs::path gt = copy_dir(g_root / "gt", "gt_nopose");
  const fs::path traj = gt / "41000001" / "41000001_frames" / "lowres_wide.traj";
  std::istringstream in(read_text(traj));
  std::string text;
  int n = 0;
  for (std::string l; std::getline(in, l); ++n)
    if (n != 2) text += l + "\n";  // drop the pose of frame 1000.200
  write_text(traj, text);
  const eval::EvalReport r = eval::evaluate((g_root / "perfect").string(), gt.string());
  EXPECT_TRUE(r.errors.empty());
  EXPECT_EQ(r.det_frames_no_pose, 1);
  EXPECT_EQ(r.det_frames, 11);
  EXPECT_EQ(r.depth_frames, 12);  // depth does not need a pose
  EXPECT_DOUBLE_EQ(r.det.map, 1.0);
}

TEST(Evaluate, KnownDepthErrorAndAbsentKinds) {
  const fs::path pred = g_root / "depth_only";
  fs::remove_all(pred);
  long long n = 0;
  double sum_rel = 0;
  for (const auto& s : io::find_scenes((g_root / "gt").string())) {
    fs::create_directories(pred / s.video_id / "depth");
    for (const auto& f : s.frames) {  // the ground truth is gt_depth/, the synthetic scenes have it
      io::DepthMM d = io::read_depth_png_mm(io::frame_path(s, f, "gt_depth", ".png"));
      std::vector<uint16_t> p(d.mm.size());
      for (size_t i = 0; i < p.size(); ++i) {
        p[i] = static_cast<uint16_t>(std::lround(d.mm[i] * 1.1));
        if (d.mm[i] > 0) {
          sum_rel += std::fabs(p[i] / 1000.0 - d.mm[i] / 1000.0) / (d.mm[i] / 1000.0);
          ++n;
        }
      }
      io::write_png_atomic((pred / s.video_id / "depth" / (s.video_id + "_" + f.ts + ".png")).string(),
                           d.width, d.height, 1, 16, p.data());
    }
  }
  const eval::EvalReport r = eval::evaluate(pred.string(), (g_root / "gt").string());
  EXPECT_EQ(r.depth.pixels, n);
  EXPECT_NEAR(r.depth.abs_rel, sum_rel / n, 1e-6);
  EXPECT_NEAR(r.depth.abs_rel, 0.1, 1e-3);
  EXPECT_EQ(r.depth.delta1, 1.0);
  EXPECT_FALSE(r.has_det());
  EXPECT_FALSE(r.has_seg());
  EXPECT_EQ(r.det_missing, 12);
  EXPECT_EQ(r.seg_missing, 12);
  const auto j = nlohmann::json::parse(eval::report_json(r));
  EXPECT_TRUE(j["boxes"]["mAP"].is_null());
  EXPECT_TRUE(j["seg"]["accuracy"].is_null());
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_eval(pred.string(), (g_root / "gt").string(), "", "", out, err), cli::kOk);
  EXPECT_NE(out.str().find("no box predictions"), std::string::npos) << out.str();
}

TEST(Evaluate, CorruptPredictionFilesAreNamedAndExitOne) {
  const fs::path pred = copy_dir(g_root / "perfect", "corrupt");
  const fs::path bad_json = pred / "41000002" / "boxes" / "41000002_1000.300.json";
  const fs::path bad_png = pred / "41000002" / "depth" / "41000002_1000.300.png";
  write_text(bad_json, "{ not json");
  write_text(bad_png, "not a png");
  const eval::EvalReport r = eval::evaluate(pred.string(), (g_root / "gt").string());
  ASSERT_EQ(r.errors.size(), 2u);
  const std::string all = r.errors[0] + "\n" + r.errors[1];
  EXPECT_NE(all.find(bad_json.string()), std::string::npos) << all;
  EXPECT_NE(all.find(bad_png.string()), std::string::npos) << all;
  EXPECT_EQ(r.depth_frames, 11);
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_eval(pred.string(), (g_root / "gt").string(), "", "", out, err), cli::kSomeFailed);
  EXPECT_NE(out.str().find(bad_json.string()), std::string::npos);
}

TEST(Evaluate, UnusablePredOrGtExitTwo) {
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_eval((g_root / "nope").string(), (g_root / "gt").string(), "", "", out, err), cli::kUsage);
  EXPECT_NE(err.str().find("nope"), std::string::npos);
  err.str("");
  EXPECT_EQ(cli::cmd_eval((g_root / "perfect").string(), (g_root / "nogt").string(), "", "", out, err), cli::kUsage);
  EXPECT_NE(err.str().find("nogt"), std::string::npos);
  fs::create_directories(g_root / "empty_pred");
  err.str("");
  EXPECT_EQ(cli::cmd_eval((g_root / "empty_pred").string(), (g_root / "gt").string(), "", "", out, err), cli::kUsage);
  EXPECT_NE(err.str().find("no prediction folder"), std::string::npos) << err.str();
  err.str("");
  EXPECT_EQ(cli::cmd_eval((g_root / "perfect").string(), (g_root / "gt").string(),
                          (g_root / "no_dir" / "x.json").string(), "", out, err),
            cli::kUsage);
  EXPECT_NE(err.str().find("x.json"), std::string::npos);
}

TEST(CmdSynth, WritesScenesAndSaysWhere) {
  const fs::path dir = g_root / "synth_cmd";
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_synth(dir.string(), synth_opt(1, 2, 9), out, err), cli::kOk) << err.str();
  EXPECT_NE(out.str().find("41000001"), std::string::npos);
  EXPECT_NE(out.str().find(dir.filename().string()), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "41000001" / "41000001_frames" / "lowres_wide" / "41000001_1000.100.png"));
  EXPECT_FALSE(fs::exists(dir / "41000002"));
  EXPECT_EQ(io::find_scenes(dir.string()).at(0).frames.size(), 2u);
  EXPECT_EQ(cli::cmd_synth(dir.string(), synth_opt(0, 2, 9), out, err), cli::kUsage);
  EXPECT_EQ(cli::cmd_synth("", synth_opt(1, 2, 9), out, err), cli::kUsage);
}

// The baseline on crafted frames: LiDAR = gt_depth = a column ramp 1 + u/100 m. Bilinear is
// exact except columns 0, 1 (1.02 m for 1.00 / 1.01 m) and 255 (3.54 m for 3.55 m), so
// AbsRel = (0.02/1.00 + 0.01/1.01 + 0.01/3.55) / 256 on every pixel row.
TEST(Evaluate, BaselineOnACraftedFrame) {
  const fs::path gt = copy_dir(g_root / "gt", "gt_ramp"), pred = g_root / "pred_ramp";
  fs::remove_all(pred);
  std::vector<uint16_t> ramp(256 * 192);
  for (int v = 0; v < 192; ++v)
    for (int u = 0; u < 256; ++u) ramp[v * 256 + u] = static_cast<uint16_t>(1000 + 10 * u);
  int frames = 0;
  for (const auto& s : io::find_scenes(gt.string())) {
    fs::create_directories(pred / s.video_id);  // no predictions: the baseline alone
    for (const auto& f : s.frames) {
      for (const char* sub : {"lowres_depth", "gt_depth"})
        io::write_png_atomic(io::frame_path(s, f, sub, ".png"), 256, 192, 1, 16, ramp.data());
      ++frames;
    }
  }
  eval::EvalOptions opt;
  opt.baseline = eval::DepthBaseline::kLidarBilinear;
  const eval::EvalReport r = eval::evaluate(pred.string(), gt.string(), opt);
  EXPECT_FALSE(r.has_depth());
  EXPECT_EQ(r.baseline_frames, frames);
  EXPECT_EQ(r.baseline_depth.pixels, frames * 256LL * 192);
  EXPECT_NEAR(r.baseline_depth.abs_rel, (0.02 + 0.01 / 1.01 + 0.01 / 3.55) / 256, 1e-7);
  EXPECT_EQ(r.baseline_depth.delta1, 1.0);
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_eval(pred.string(), gt.string(), "", "lidar-bilinear", out, err), cli::kOk);
  EXPECT_NE(out.str().find("baseline"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("lidar-bilinear"), std::string::npos) << out.str();
  EXPECT_EQ(cli::cmd_eval(pred.string(), gt.string(), "", "cubic", out, err), cli::kUsage);
  EXPECT_NE(err.str().find("lidar-bilinear"), std::string::npos) << err.str();
}

// Ego-motion against the scene's trajectory: a prediction standing still is the identity
// baseline itself, so both rows agree.
TEST(Evaluate, StandingStillEgomotionEqualsTheIdentityBaseline) {
  const fs::path pred = g_root / "ego_still";
  fs::remove_all(pred);
  for (const auto& s : io::find_scenes((g_root / "gt").string())) {
    fs::create_directories(pred / s.video_id);
    std::string traj;
    for (const auto& f : s.frames) traj += f.ts + " 0 0 0 0 0 0\n";
    write_text(pred / s.video_id / "egomotion.traj", traj);
  }
  const eval::EvalReport r = eval::evaluate(pred.string(), (g_root / "gt").string());
  ASSERT_TRUE(r.has_ego());
  EXPECT_EQ(r.rpe.pairs, 10);
  EXPECT_NEAR(r.rpe.mean_trans(), r.rpe.identity_trans(), 1e-9);
  EXPECT_NEAR(r.rpe.mean_rot_deg(), r.rpe.identity_rot_deg(), 1e-6);
  EXPECT_GT(r.rpe.identity_trans(), 0.001);
  EXPECT_FALSE(r.has_pose());
  EXPECT_EQ(r.pose_missing, 2);
}
