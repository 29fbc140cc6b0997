// The public API: bad requests and frames throw mmism::Error (never crash), tasks missing from
// the file are named, the §0 input preparation, and one Model shared by two threads with
// separate States gives exactly the single-thread results.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <thread>

#include <mmism/mmism.h>
#include "src/model/model_impl.h"
#include "tests/model/test_frame.h"

namespace {

using mmism::test::make_frame;
using mmism::test::TestFrame;

const std::string kDir = MMISM_GOLDEN_DIR "/model_weights/";
const std::string kAll = kDir + "random.safetensors";
const std::string kDepthOnly = kDir + "depth_only.safetensors";

std::shared_ptr<const mmism::Model> load_all(int threads = 1) {
  mmism::Options o;
  o.threads = threads;
  return mmism::Model::load(kAll, o);
}

void expect_error(const std::function<void()>& fn, const std::string& part) {
  try {
    fn();
    ADD_FAILURE() << "no mmism::Error (expected one mentioning '" << part << "')";
  } catch (const mmism::Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

TEST(Tasks, ParseAndStr) {
  mmism::Tasks t = mmism::Tasks::parse(" det, depth ");
  EXPECT_EQ(t, mmism::Task::Det | mmism::Task::Depth);
  EXPECT_EQ(t.str(), "depth,det");
  EXPECT_EQ(mmism::Tasks::parse("all").str(), "depth,seg,pose,det,ego");
  EXPECT_EQ(mmism::Tasks::parse(mmism::Tasks::all().str()).str(), mmism::Tasks::all().str());
  expect_error([] { mmism::Tasks::parse("depth,sef"); }, "sef");
  expect_error([] { mmism::Tasks::parse(""); }, "empty");
}

TEST(Tasks, BitSet) {
  using mmism::Task;
  const mmism::Tasks ds = Task::Depth | Task::Seg;
  EXPECT_TRUE(ds.has(Task::Depth) && ds.has(Task::Seg));
  EXPECT_FALSE(ds.has(Task::Pose) || ds.has(Task::Det) || ds.has(Task::Ego));
  EXPECT_EQ(ds, mmism::Tasks::parse("seg,depth"));
  EXPECT_EQ(ds.without(Task::Seg), mmism::Tasks(Task::Depth));
  EXPECT_EQ((ds & (Task::Seg | Task::Det)).str(), "seg");
  EXPECT_FALSE(mmism::Tasks().any());
  EXPECT_EQ(mmism::Tasks().str(), "");
  // The bits are the C API's masks; bits beyond the five tasks are dropped.
  EXPECT_EQ(mmism::Tasks(Task::Det).bits(), 8u);
  EXPECT_EQ(mmism::Tasks::all().bits(), 31u);
  EXPECT_EQ(mmism::Tasks::from_bits(0xffffffffu), mmism::Tasks::all());
  mmism::Tasks t;
  t |= Task::Ego;
  EXPECT_EQ(t.str(), "ego");
}

TEST(Version, MacrosMatchTheProjectAndTheLibrary) {
  const std::string macros = std::to_string(MMISM_VERSION_MAJOR) + "." +
                             std::to_string(MMISM_VERSION_MINOR) + "." +
                             std::to_string(MMISM_VERSION_PATCH);
  EXPECT_EQ(macros, MMISM_PROJECT_VERSION) << "update include/mmism/version.h with project(VERSION)";
  EXPECT_EQ(std::string(MMISM_VERSION_STRING), macros);
  EXPECT_EQ(std::string(mmism::version()), macros);
}

TEST(ModelLoad, BadFiles) {
  expect_error([] { mmism::Model::load("/nonexistent/x.safetensors"); }, "/nonexistent/x.safetensors");
  std::string junk = "definitely not a safetensors file";
  expect_error([&] { mmism::Model::load_from_memory(junk.data(), junk.size(), {}, "junk.bin"); }, "junk.bin");
  expect_error([] { mmism::Model::load_from_memory(nullptr, 0); }, "<memory>");
}

TEST(ModelLoad, FromMemoryMatchesFile) {
  std::ifstream in(kAll, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto a = load_all();
  mmism::Options o;
  o.threads = 1;
  auto b = mmism::Model::load_from_memory(bytes.data(), bytes.size(), o, "mem");
  EXPECT_EQ(a->checksum(), b->checksum());
  EXPECT_EQ(a->available_tasks().str(), "depth,seg,pose,det,ego");
  EXPECT_EQ(a->input_width(), 256);
  EXPECT_EQ(a->input_height(), 192);
  EXPECT_EQ(a->seg_class_names().size(), 150u);
  EXPECT_EQ(a->det_class_names().size(), 17u);
  TestFrame f = make_frame(0);
  auto sa = a->new_state(), sb = b->new_state();
  auto ra = a->run(f.frame, mmism::Tasks::parse("depth"), *sa);
  auto rb = b->run(f.frame, mmism::Tasks::parse("depth"), *sb);
  EXPECT_EQ(ra.depth, rb.depth);
}

TEST(ModelRun, BadFrames) {
  auto m = load_all();
  auto s = m->new_state();
  const mmism::Tasks all = mmism::Tasks::all();
  TestFrame t = make_frame(0);
  {
    mmism::Frame f = t.frame;
    f.rgb = nullptr;
    expect_error([&] { m->run(f, all, *s); }, "rgb is null");
  }
  {
    mmism::Frame f = t.frame;
    f.width = 320;
    f.height = 240;
    expect_error([&] { m->run(f, all, *s); }, "resize");
  }
  {
    mmism::Frame f = t.frame;
    std::vector<float> grid(48 * 64, 2.f);
    f.sparse_grid = grid.data();
    expect_error([&] { m->run(f, all, *s); }, "both");
  }
  {
    mmism::Frame f = t.frame;
    f.depth = nullptr;
    expect_error([&] { m->run(f, all, *s); }, "neither");
  }
  {
    mmism::Frame f = t.frame;
    f.fx = std::numeric_limits<float>::quiet_NaN();
    expect_error([&] { m->run(f, all, *s); }, "intrinsics");
  }
  {
    mmism::Frame f = t.frame;
    f.fy = -3;
    expect_error([&] { m->run(f, all, *s); }, "intrinsics");
  }
  {
    mmism::Frame f = t.frame;
    f.pose[5] = std::numeric_limits<double>::infinity();
    expect_error([&] { m->run(f, all, *s); }, "pose");
  }
  {
    mmism::Frame f = t.frame;
    std::vector<float> pts(10 * 7, 0.5f);
    pts[33] = std::numeric_limits<float>::quiet_NaN();
    f.points = pts.data();
    f.num_points = 10;
    expect_error([&] { m->run(f, mmism::Tasks::parse("det"), *s); }, "points");
  }
  expect_error([&] { m->run(t.frame, mmism::Tasks{}, *s); }, "no task");
  // A State of another Model.
  auto other = load_all();
  auto s2 = other->new_state();
  expect_error([&] { m->run(t.frame, all, *s2); }, "another Model");
  // After all that the State still works.
  EXPECT_NO_THROW(m->run(t.frame, mmism::Tasks::parse("depth"), *s));
}

TEST(ModelRun, TaskMissingFromFile) {
  mmism::Options o;
  o.threads = 1;
  auto m = mmism::Model::load(kDepthOnly, o);
  EXPECT_EQ(m->available_tasks().str(), "depth");
  auto s = m->new_state();
  TestFrame t = make_frame(0);
  try {
    m->run(t.frame, mmism::Tasks::parse("depth,seg,det"), *s);
    ADD_FAILURE() << "no error";
  } catch (const mmism::Error& e) {
    std::string w = e.what();
    EXPECT_NE(w.find("seg,det"), std::string::npos) << w;
    EXPECT_NE(w.find(kDepthOnly), std::string::npos) << w;
  }
  mmism::Result r = m->run(t.frame, mmism::Tasks::parse("depth"), *s);
  EXPECT_EQ(r.depth.size(), 256u * 192u);
}

TEST(ModelRun, InputPreparation) {
  auto m = load_all();
  auto s = m->new_state();
  TestFrame t = make_frame(1);
  // Grid cells sampled at (4r+2, 4c+2): plant NaN, negative and too-far values there.
  const int W = 256;
  t.depth[(4 * 3 + 2) * W + (4 * 5 + 2)] = std::numeric_limits<float>::quiet_NaN();
  t.depth[(4 * 4 + 2) * W + (4 * 5 + 2)] = -1.f;
  t.depth[(4 * 5 + 2) * W + (4 * 5 + 2)] = 10.5f;
  t.depth[(4 * 6 + 2) * W + (4 * 5 + 2)] = 10.0f;
  m->run(t.frame, mmism::Tasks::parse("depth"), *s);
  std::vector<float> sp, rgb;
  std::vector<int64_t> shape;
  ASSERT_TRUE(s->tensor("input.sparse", sp, shape));
  ASSERT_EQ(shape, (std::vector<int64_t>{1, 2, 48, 64}));
  for (int r = 0; r < 48; ++r)
    for (int c = 0; c < 64; ++c) {
      float d = t.depth[(4 * r + 2) * W + (4 * c + 2)];
      float want = (d > 0.f && d <= 10.f) ? d : 0.f;
      ASSERT_EQ(sp[r * 64 + c], want) << r << "," << c;
      ASSERT_EQ(sp[48 * 64 + r * 64 + c], want > 0 ? 1.f : 0.f) << r << "," << c;
    }
  ASSERT_TRUE(s->tensor("input.rgb", rgb, shape));
  ASSERT_EQ(shape, (std::vector<int64_t>{192, 256, 3}));
  for (size_t i = 0; i < rgb.size(); ++i) ASSERT_EQ(rgb[i], float(t.rgb[i]));
  std::vector<float> c5;
  ASSERT_TRUE(s->tensor("backbone_rgb.c5", c5, shape));
  EXPECT_EQ(shape, (std::vector<int64_t>{1, 400, 6, 8}));
  EXPECT_FALSE(s->tensor("no.such.tensor", c5, shape));
}

TEST(ModelRun, ResultsFilled) {
  auto m = load_all();
  auto s = m->new_state();
  TestFrame a = make_frame(0), b = make_frame(1);
  mmism::Result r1 = m->run(a.frame, mmism::Tasks::all(), *s);
  EXPECT_EQ(r1.width, 256);
  EXPECT_EQ(r1.height, 192);
  EXPECT_EQ(r1.depth.size(), 256u * 192u);
  EXPECT_EQ(r1.labels.size(), 256u * 192u);
  EXPECT_FALSE(r1.has_ego);  // first frame of the State
  for (float d : r1.depth) ASSERT_TRUE(d >= 0.1f - 1e-5f && d <= 10.f + 1e-4f) << d;
  for (size_t i = 1; i < r1.people.size(); ++i) EXPECT_GE(r1.people[i - 1].score, r1.people[i].score);
  for (const auto& b3 : r1.boxes) {
    EXPECT_GE(b3.label, 0);
    EXPECT_LT(b3.label, 17);
  }
  ASSERT_FALSE(r1.timings.empty());
  EXPECT_EQ(r1.timings.back().name, "total");
  mmism::Result r2 = m->run(b.frame, mmism::Tasks::all(), *s);
  EXPECT_TRUE(r2.has_ego);
  for (double v : r2.ego) EXPECT_TRUE(std::isfinite(v));
  s->reset();
  mmism::Result r3 = m->run(b.frame, mmism::Tasks::parse("ego"), *s);
  EXPECT_FALSE(r3.has_ego);
}

void expect_same(const mmism::Result& a, const mmism::Result& b) {
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_EQ(a.labels, b.labels);
  ASSERT_EQ(a.people.size(), b.people.size());
  for (size_t i = 0; i < a.people.size(); ++i) {
    EXPECT_EQ(a.people[i].score, b.people[i].score);
    for (int j = 0; j < 17; ++j) {
      EXPECT_EQ(a.people[i].keypoints[j].x, b.people[i].keypoints[j].x);
      EXPECT_EQ(a.people[i].keypoints[j].y, b.people[i].keypoints[j].y);
    }
  }
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  for (size_t i = 0; i < a.boxes.size(); ++i) {
    EXPECT_EQ(a.boxes[i].label, b.boxes[i].label);
    EXPECT_EQ(a.boxes[i].score, b.boxes[i].score);
    EXPECT_EQ(a.boxes[i].center, b.boxes[i].center);
    EXPECT_EQ(a.boxes[i].centroid, b.boxes[i].centroid);
  }
  EXPECT_EQ(a.has_ego, b.has_ego);
  EXPECT_EQ(a.ego, b.ego);
}

TEST(ModelRun, TwoThreadsShareOneModel) {
  auto m = load_all(1);
  const mmism::Tasks all = mmism::Tasks::all();
  TestFrame f0 = make_frame(0), f1 = make_frame(1), f2 = make_frame(2), f3 = make_frame(3);
  // Single-threaded reference: two streams, one after the other.
  std::vector<mmism::Result> ref_a, ref_b;
  {
    auto s = m->new_state();
    ref_a.push_back(m->run(f0.frame, all, *s));
    ref_a.push_back(m->run(f1.frame, all, *s));
    s->reset();
    ref_b.push_back(m->run(f2.frame, all, *s));
    ref_b.push_back(m->run(f3.frame, all, *s));
  }
  std::vector<mmism::Result> got_a, got_b;
  std::string err_a, err_b;
  auto stream = [&](const TestFrame* x, const TestFrame* y, std::vector<mmism::Result>* out, std::string* err) {
    try {
      auto s = m->new_state();
      out->push_back(m->run(x->frame, all, *s));
      out->push_back(m->run(y->frame, all, *s));
    } catch (const std::exception& e) {
      *err = e.what();
    }
  };
  std::thread ta(stream, &f0, &f1, &got_a, &err_a), tb(stream, &f2, &f3, &got_b, &err_b);
  ta.join();
  tb.join();
  ASSERT_EQ(err_a, "");
  ASSERT_EQ(err_b, "");
  ASSERT_EQ(got_a.size(), 2u);
  ASSERT_EQ(got_b.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    SCOPED_TRACE(i);
    expect_same(ref_a[i], got_a[i]);
    expect_same(ref_b[i], got_b[i]);
  }
  EXPECT_TRUE(got_a[1].has_ego);
}

TEST(ModelRun, TheSequenceMovesBetweenStates) {
  // Frames of one video on two States (mmism run's frames in flight): the ego-motion features
  // copied from the State that ran frame t, in its progress callback at "network2d" (while that
  // frame's 3D part is still to run), into the one that runs t+1 give the single-State results.
  const mmism::Tasks all = mmism::Tasks::all();
  TestFrame f[3] = {make_frame(0), make_frame(1), make_frame(2)};
  std::vector<mmism::Result> ref;
  {
    auto m = load_all(1);
    auto s = m->new_state();
    for (const TestFrame& x : f) ref.push_back(m->run(x.frame, all, *s));
  }
  mmism::State* running = nullptr;
  std::vector<float> handed;
  int copies = 0;
  mmism::Options o;
  o.threads = 1;
  o.progress = [&](const std::string& part, double) {
    if (part == "network2d") {
      running->copy_sequence_to(handed);
      ++copies;
    }
    return true;
  };
  auto m = mmism::Model::load(kAll, o);
  std::unique_ptr<mmism::State> states[2] = {m->new_state(), m->new_state()};
  std::vector<float> before;
  states[0]->copy_sequence_to(before);
  EXPECT_TRUE(before.empty()) << "a fresh State has no previous frame";
  for (int t = 0; t < 3; ++t) {
    SCOPED_TRACE(t);
    running = states[t % 2].get();
    if (t > 0) running->set_sequence(handed);
    mmism::Result r = m->run(f[t].frame, all, *running);
    expect_same(ref[t], r);
  }
  EXPECT_EQ(copies, 3);
  EXPECT_EQ(handed.size(), 256u * 6u * 8u);

  // An empty sequence is a reset; one that does not fit is an Error that names the sizes.
  states[0]->set_sequence({});
  EXPECT_FALSE(m->run(f[1].frame, mmism::Tasks::parse("ego"), *states[0]).has_ego);
  expect_error([&] { states[0]->set_sequence(std::vector<float>(7, 0.f)); }, "7 floats do not fit");
  auto depth_only = mmism::Model::load(kDepthOnly);
  auto d = depth_only->new_state();
  d->copy_sequence_to(before);
  EXPECT_TRUE(before.empty()) << "weights without ego-motion carry nothing";
  expect_error([&] { d->set_sequence(handed); }, "do not fit");
}

TEST(ModelRun, OutputsDoNotDependOnTheTeam) {
  // What lets the team governor (Options::adapt_threads) switch teams between frames: one
  // thread and two give the same results, bit for bit.
  auto m = load_all(2);
  const mmism::Tasks all = mmism::Tasks::all();
  TestFrame f0 = make_frame(0), f1 = make_frame(1);
  auto one = m->new_state(), two = m->new_state();
  one->set_threads(1);
  two->set_adaptive_threads(false);
  for (const TestFrame* f : {&f0, &f1}) {
    mmism::Result a = m->run(f->frame, all, *one), b = m->run(f->frame, all, *two);
    EXPECT_EQ(a.threads, 1);
    EXPECT_EQ(b.threads, 2);
    expect_same(a, b);
  }
}

// The lane of every stage of one frame, by name (" cpu" parts included).
std::map<std::string, int> lanes(const mmism::Result& r) {
  std::map<std::string, int> l;
  for (const mmism::StageTime& t : r.timings) l[t.name] = t.lane;
  return l;
}

TEST(ModelRun, TwoThreadsRunTheDepthHeadBesideThe2DHeads) {
  // At two threads the neck and the heads (lane 1) run beside the depth head, det.sampling and
  // sa1's FPS and grid (lane 2), one thread each; everything else, and every stage of a
  // 1-thread frame or of a frame without det, on the whole team (lane 0).
  auto m = load_all(2);
  auto s = m->new_state();
  s->set_adaptive_threads(false);
  TestFrame f = make_frame(0);
  auto two = lanes(m->run(f.frame, mmism::Tasks::all(), *s));
  for (const char* n : {"neck", "head_seg", "head_pose", "pose_decode", "head_egomotion"})
    EXPECT_EQ(two[n], 1) << n;
  for (const char* n : {"head_depth", "det.sampling", "sa1.sampling"}) EXPECT_EQ(two[n], 2) << n;
  for (const char* n : {"input", "backbone_rgb", "backbone_spd", "backbone_pc.sa1", "sa1.fps cpu",
                        "sa1.mlp cpu", "backbone_pc.sa2", "det.nms", "total"})
    EXPECT_EQ(two[n], 0) << n;
  auto no_det = lanes(m->run(f.frame, mmism::Tasks::parse("depth,seg,pose,ego"), *s));
  s->set_threads(1);
  auto one = lanes(m->run(f.frame, mmism::Tasks::all(), *s));
  EXPECT_EQ(one.size() + 1, two.size());  // sa1.sampling is a stage of its own only beside
  EXPECT_EQ(one.count("sa1.sampling"), 0u);
  for (const auto* l : {&one, &no_det})
    for (const auto& [name, lane] : *l) EXPECT_EQ(lane, 0) << name;
}

TEST(ModelRun, TwoThreadsReportWhenTheLanesStart) {
  // "network2d.lanes" (the I/O window of `mmism run`) only when the lanes run: before them.
  std::vector<std::string> seen;
  mmism::Options o;
  o.threads = 2;
  o.adapt_threads = false;
  o.progress = [&](const std::string& part, double) {
    seen.push_back(part);
    return true;
  };
  auto m = mmism::Model::load(kAll, o);
  auto s = m->new_state();
  TestFrame f = make_frame(0);
  m->run(f.frame, mmism::Tasks::all(), *s);
  EXPECT_EQ(seen, (std::vector<std::string>{"network2d.lanes", "network2d.front", "network2d", "detector3d"}));
  seen.clear();
  m->run(f.frame, mmism::Tasks::parse("depth,seg,pose,ego"), *s);  // no 3D branch: no lanes
  EXPECT_EQ(seen, (std::vector<std::string>{"network2d.front", "network2d"}));
}

TEST(ModelRun, AnErrorInTheDepthLaneReachesTheCaller) {
  // The 3D state of another Model: the depth lane's run_front() throws beside the heads' lane;
  // the caller gets the Error after both lanes, and the State works again once repaired.
  auto m = load_all(2), other = load_all(2);
  auto s = m->new_state();
  s->set_adaptive_threads(false);
  TestFrame f = make_frame(0);
  const mmism::Result good = m->run(f.frame, mmism::Tasks::all(), *s);
  auto& impl = mmism::detail::Access::impl(*s);
  auto own = std::move(impl.s3d);
  impl.s3d = mmism::detail::Access::impl(*other).det3d->make_state();
  expect_error([&] { m->run(f.frame, mmism::Tasks::all(), *s); }, "different Detector3D");
  impl.s3d = std::move(own);
  s->reset();  // the ego head saw the failed frame: start the sequence again, as for `good`
  expect_same(good, m->run(f.frame, mmism::Tasks::all(), *s));
}

TEST(ModelRun, ReusedResultEqualsAFreshOne) {
  auto m = load_all();
  auto s = m->new_state(), fresh_state = m->new_state();
  TestFrame a = make_frame(0), b = make_frame(1);
  mmism::Result reused;
  m->run(a.frame, mmism::Tasks::all(), *s, reused);
  m->run(a.frame, mmism::Tasks::all(), *fresh_state);
  m->run(b.frame, mmism::Tasks::all(), *s, reused);
  expect_same(m->run(b.frame, mmism::Tasks::all(), *fresh_state), reused);
  // Fewer tasks: the fields of the others are emptied, not left from the last frame.
  m->run(b.frame, mmism::Task::Pose, *s, reused);
  EXPECT_TRUE(reused.depth.empty());
  EXPECT_TRUE(reused.labels.empty());
  EXPECT_TRUE(reused.boxes.empty());
  EXPECT_FALSE(reused.has_ego);
  expect_same(m->run(b.frame, mmism::Task::Pose, *fresh_state), reused);
}

}  // namespace

namespace {

TEST(ModelRun, ProgressCallbackReportsPartsAndCanAbort) {
  std::vector<std::pair<std::string, double>> seen;
  mmism::Options o;
  o.threads = 1;
  o.progress = [&](const std::string& part, double f) {
    seen.emplace_back(part, f);
    return true;
  };
  auto m = mmism::Model::load(kAll, o);
  auto s = m->new_state();
  TestFrame a = make_frame(0);
  m->run(a.frame, mmism::Tasks::all(), *s);
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen[0].first, "network2d.front");
  EXPECT_DOUBLE_EQ(seen[0].second, 0.25);
  EXPECT_EQ(seen[1].first, "network2d");
  EXPECT_DOUBLE_EQ(seen[1].second, 0.5);
  EXPECT_EQ(seen[2].first, "detector3d");
  EXPECT_DOUBLE_EQ(seen[2].second, 1.0);

  // Returning false aborts with a clear Error, and the State stays usable.
  o.progress = [](const std::string&, double) { return false; };
  auto aborting = mmism::Model::load(kAll, o);
  auto s2 = aborting->new_state();
  try {
    aborting->run(a.frame, mmism::Tasks::parse("depth"), *s2);
    FAIL() << "expected an abort";
  } catch (const mmism::Error& e) {
    EXPECT_NE(std::string(e.what()).find("aborted"), std::string::npos) << e.what();
  }
}

}  // namespace
