// Network2D: loads the 2D parts the weights file's tasks need, plans every buffer once in
// make_state(), and runs only the sub-graph a request needs.
//
// Buffer layout (zero-copy concatenation). The depth head's encoder features are
// E_i = C_{i+1} ‖ S_{i+1}; with batch 1 and CHW a channel concat is adjacent memory, so one buffer
// `cat[i]` per level holds [C_i ‖ S_i] and the backbones write C and S straight into it;
// E4 = C5 ‖ S5 is also the ego-motion head's input. Stage tensors are views into these buffers;
// Network2D::stage copies a view out on request (dumps and tests only).
#include "src/model/network2d.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <sstream>

#include "backbones/regnet.h"
#include "backbones/sparse_depth.h"
#include "heads/depth_head.h"
#include "heads/egomotion_head.h"
#include "heads/pose_decode.h"
#include "heads/pose_head.h"
#include "heads/seg_head.h"
#include "neck/bifpn.h"
#include "src/runtime/stage_timer.h"

namespace mmism {

namespace {

// Which outputs of the last run are valid.
enum Group { kRgb, kSpd, kDepth, kNeck, kSeg, kPose, kEgo, kEgoFeat, kGroups };

struct StageView {
  const float* data = nullptr;  // nullptr: labels (uint8 source)
  Shape shape;
  Group group;
};

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s.empty() ? "none" : s;
}

}  // namespace

class Network2DState {
 public:
  // The backbones use all of it; the depth head its start and the other heads the rest
  // (depth_scratch, heads_scratch), so that the two can run beside each other.
  Tensor scratch;
  float* depth_scratch = nullptr;
  float* heads_scratch = nullptr;
  std::array<Tensor, 5> cat;  // index 1..4 used: [C_i ‖ S_i] = E_{i-1}; E4 in e4
  Tensor e4;
  std::array<CHW, 5> c;       // C1..C5 views
  std::array<CHW, 4> s;       // S2..S5 views
  RegNetX400MF::Work rgb_work;
  SparseDepthBackbone::Work spd_work;
  DepthHead::Work depth_work;
  BiFPN::Work neck_work;
  SegHead::Work seg_work;
  PoseHead::Work pose_work;
  PoseDecoder::Work decode_work;
  EgoMotionHead::Work ego_work;

  Tensor disp0, depth;
  std::array<Tensor, 4> p;  // neck.p2..p5
  Tensor logits, prob;
  std::vector<uint8_t> labels;
  std::array<Tensor, PoseHead::kHeads> pose_maps;
  std::vector<PoseDetection> poses;
  Tensor detections, joint_scores;
  Tensor ego_pose;  // [1, 6]
  bool ego_valid = false;

  std::array<bool, kGroups> computed{};
  std::map<std::string, StageView> views;
  mutable std::map<std::string, Tensor> cache;  // stage() copies
};

}  // namespace mmism

void std::default_delete<mmism::Network2DState>::operator()(mmism::Network2DState* p) const {
  delete p;
}

namespace mmism {

struct Network2D::Impl {
  Config cfg;
  std::string source;
  int H = 0, W = 0, sh = 0, sw = 0;
  bool rgb = false, spd = false, depth = false, neck = false, seg = false, pose = false, ego = false;
  RegNetX400MF backbone_rgb;
  SparseDepthBackbone backbone_spd;
  BiFPN bifpn;
  DepthHead head_depth;
  SegHead head_seg;
  PoseHead head_pose;
  PoseDecoder decoder;
  EgoMotionHead head_ego;
  std::vector<std::string> loaded;  // tasks runnable
};

Network2D::Network2D(const WeightsFile& weights, const Config& cfg) : impl_(new Impl) {
  Impl& m = *impl_;
  m.cfg = cfg;
  m.source = weights.source();
  m.H = cfg.input_height;
  m.W = cfg.input_width;
  if (m.H <= 0 || m.W <= 0 || m.H % 32 != 0 || m.W % 32 != 0)
    throw WeightsError(m.source + ": input size " + std::to_string(m.W) + "x" + std::to_string(m.H) +
                       " is not a multiple of 32");
  m.sh = m.H / 4;
  m.sw = m.W / 4;
  const bool det = cfg.has_task("det");
  const bool fusion = det && cfg.semantic_fusion;
  m.depth = cfg.has_task("depth") || det;
  m.ego = cfg.has_task("ego");
  m.seg = cfg.has_task("seg") || fusion;
  m.pose = cfg.has_task("pose");
  m.neck = m.seg || m.pose;
  m.spd = m.depth || m.ego;
  m.rgb = m.spd || m.neck;
  if (m.rgb) m.backbone_rgb = RegNetX400MF(weights, "backbone_rgb.", m.H, m.W);
  if (m.spd) m.backbone_spd = SparseDepthBackbone(weights, "backbone_spd.", m.sh, m.sw);
  const RegNetX400MF& r = m.backbone_rgb;
  if (m.depth) {
    std::array<int, 5> ec{}, eh{}, ew{};
    for (int i = 0; i < 5; ++i) {
      ec[i] = r.channels(i + 1) + (i > 0 ? m.backbone_spd.channels(i + 1) : 0);
      eh[i] = r.height(i + 1);
      ew[i] = r.width(i + 1);
    }
    m.head_depth = DepthHead(weights, "head_depth.", ec, eh, ew, cfg.min_depth, cfg.max_depth);
  }
  if (m.neck)
    m.bifpn = BiFPN(weights, "neck.", {r.channels(2), r.channels(3), r.channels(4), r.channels(5)},
                    r.height(2), r.width(2));
  if (m.seg)
    m.head_seg = SegHead(weights, "head_seg.", r.height(2), r.width(2), m.H, m.W,
                         int(cfg.seg_class_names.size()));
  if (m.pose) {
    if (cfg.pose_num_joints != PoseDecoder::kJoints)
      throw WeightsError(m.source + ": config pose_num_joints = " + std::to_string(cfg.pose_num_joints) +
                         ", this library supports 17 (COCO)");
    if (cfg.output_stride != m.H / r.height(2))
      throw WeightsError(m.source + ": config output_stride = " + std::to_string(cfg.output_stride) +
                         " but the pose head runs at stride " + std::to_string(m.H / r.height(2)));
    m.head_pose = PoseHead(weights, "head_pose.", cfg.pose_num_joints, r.height(2), r.width(2));
    PoseDecodeParams dp;
    dp.top_k = cfg.pose_top_k;
    dp.joint_threshold = cfg.pose_joint_threshold;
    dp.snap_ratio = cfg.pose_snap_ratio;
    dp.output_stride = cfg.output_stride;
    m.decoder = PoseDecoder(r.height(2), r.width(2), dp);
  }
  if (m.ego)
    m.head_ego = EgoMotionHead(weights, "head_egomotion.", r.channels(5) + m.backbone_spd.channels(5),
                               r.height(5), r.width(5));
  if (m.depth) m.loaded.push_back("depth");
  if (m.seg) m.loaded.push_back("seg");
  if (m.pose) m.loaded.push_back("pose");
  if (m.ego) m.loaded.push_back("ego");
}

Network2D::~Network2D() = default;

bool Network2D::supports(const Net2DRequest& req, std::string* missing) const {
  const Impl& m = *impl_;
  std::vector<std::string> miss;
  if (req.depth && !m.depth) miss.push_back("depth");
  if (req.seg && !m.seg) miss.push_back("seg");
  if (req.pose && !m.pose) miss.push_back("pose");
  if (req.ego && !m.ego) miss.push_back("ego");
  if (missing) *missing = join(miss);
  return miss.empty();
}

std::unique_ptr<Network2DState> Network2D::make_state() const {
  const Impl& m = *impl_;
  std::unique_ptr<Network2DState> st(new Network2DState);
  Network2DState& s = *st;
  size_t scratch = 1, depth_scratch = 0, heads_scratch = 1;  // backbones, depth head, others
  auto add_view = [&](const std::string& name, const float* data, Shape shape, Group g) {
    s.views[name] = StageView{data, std::move(shape), g};
  };
  if (m.rgb) {
    const RegNetX400MF& r = m.backbone_rgb;
    scratch = std::max(scratch, r.scratch_floats());
    for (int i = 1; i <= 4; ++i) {
      const int sc = (m.spd && i >= 2) ? m.backbone_spd.channels(i) : 0;
      const int h = r.height(i), w = r.width(i);
      s.cat[i].resize({1, r.channels(i) + sc, h, w});
      s.c[i - 1] = CHW{s.cat[i].data(), r.channels(i), h, w};
      if (sc) s.s[i - 2] = CHW{s.c[i - 1].data + s.c[i - 1].numel(), sc, h, w};
    }
    const int s5 = m.spd ? m.backbone_spd.channels(5) : 0;
    const int h5 = r.height(5), w5 = r.width(5);
    s.e4.resize({1, r.channels(5) + s5, h5, w5});
    s.c[4] = CHW{s.e4.data(), r.channels(5), h5, w5};
    if (s5) s.s[3] = CHW{s.e4.data() + s.c[4].numel(), s5, h5, w5};
    r.plan(s.rgb_work);
    for (int i = 0; i < 5; ++i)
      add_view("backbone_rgb.c" + std::to_string(i + 1), s.c[i].data, {1, s.c[i].c, s.c[i].h, s.c[i].w}, kRgb);
  }
  if (m.spd) {
    scratch = std::max(scratch, m.backbone_spd.scratch_floats());
    m.backbone_spd.plan(s.spd_work);
    for (int i = 0; i < 4; ++i)
      add_view("backbone_spd.s" + std::to_string(i + 2), s.s[i].data, {1, s.s[i].c, s.s[i].h, s.s[i].w}, kSpd);
    if (m.ego) add_view("ego.features", s.e4.data(), s.e4.shape(), kEgoFeat);
  }
  if (m.depth) {
    depth_scratch = m.head_depth.scratch_floats();
    m.head_depth.plan(s.depth_work);
    s.disp0.resize({1, 1, m.H, m.W});
    s.depth.resize({1, 1, m.H, m.W});
    add_view("head_depth.disp0", s.disp0.data(), s.disp0.shape(), kDepth);
    add_view("head_depth.depth", s.depth.data(), s.depth.shape(), kDepth);
  }
  if (m.neck) {
    heads_scratch = std::max(heads_scratch, m.bifpn.scratch_floats());
    m.bifpn.plan(s.neck_work);
    for (int i = 0; i < 4; ++i) {
      s.p[i].resize({1, BiFPN::kChannels, m.bifpn.height(i + 2), m.bifpn.width(i + 2)});
      add_view("neck.p" + std::to_string(i + 2), s.p[i].data(), s.p[i].shape(), kNeck);
    }
  }
  if (m.seg) {
    heads_scratch = std::max(heads_scratch, m.head_seg.scratch_floats());
    m.head_seg.plan(s.seg_work);
    const int nc = m.head_seg.num_classes();
    s.logits.resize({1, nc, m.bifpn.height(2), m.bifpn.width(2)});
    s.prob.resize(s.logits.shape());
    s.labels.assign(size_t(m.H) * m.W, 0);
    add_view("head_seg.logits", s.logits.data(), s.logits.shape(), kSeg);
    add_view("head_seg.prob", s.prob.data(), s.prob.shape(), kSeg);
    add_view("head_seg.labels", nullptr, {1, m.H, m.W}, kSeg);
  }
  if (m.pose) {
    heads_scratch = std::max(heads_scratch, m.head_pose.scratch_floats());
    m.head_pose.plan(s.pose_work);
    m.decoder.plan(s.decode_work);
    for (int i = 0; i < PoseHead::kHeads; ++i) {
      s.pose_maps[i].resize({1, m.head_pose.out_channels(i), m.bifpn.height(2), m.bifpn.width(2)});
      add_view(std::string("head_pose.") + PoseHead::head_name(i), s.pose_maps[i].data(),
               s.pose_maps[i].shape(), kPose);
    }
    const int K = m.decoder.k();
    s.poses.assign(size_t(K), PoseDetection{});
    s.detections.resize({K, PoseDecoder::kDetCols});
    s.joint_scores.resize({K, PoseDecoder::kJoints});
    add_view("head_pose.detections", s.detections.data(), s.detections.shape(), kPose);
    add_view("head_pose.joint_scores", s.joint_scores.data(), s.joint_scores.shape(), kPose);
  }
  if (m.ego) {
    heads_scratch = std::max(heads_scratch, m.head_ego.scratch_floats());
    m.head_ego.plan(s.ego_work);
    s.ego_pose.resize({1, 6});
    add_view("head_egomotion.pose", s.ego_pose.data(), s.ego_pose.shape(), kEgo);
  }
  // The heads' part starts on a 64-byte boundary, as the buffer does.
  const size_t heads_offset = (depth_scratch + 15) / 16 * 16;
  s.scratch.resize({int64_t(std::max(scratch, heads_offset + heads_scratch))});
  s.depth_scratch = s.scratch.data();
  s.heads_scratch = s.scratch.data() + heads_offset;
  // Touch every planned page now so the first run does not pay the page faults (the modules'
  // plan() touch their own work buffers).
  for (Tensor* t : {&s.scratch, &s.e4, &s.disp0, &s.depth, &s.logits, &s.prob, &s.detections,
                    &s.joint_scores, &s.ego_pose})
    t->fill(0.f);
  for (Tensor& t : s.cat) t.fill(0.f);
  for (Tensor& t : s.p) t.fill(0.f);
  for (Tensor& t : s.pose_maps) t.fill(0.f);
  return st;
}

void Network2D::run(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req, Network2DState& s,
                    int threads, std::vector<StageTime>* timings) const {
  run_front(rgb, sparse, req, s, threads, timings);
  run_heads(req, s, threads, timings);
}

void Network2D::run_front(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req, Network2DState& s,
                          int threads, std::vector<StageTime>* timings) const {
  run_backbones(rgb, sparse, req, s, threads, timings);
  run_depth(req, s, threads, timings);
}

void Network2D::run_backbones(ConstCHW rgb, ConstCHW sparse, const Net2DRequest& req,
                              Network2DState& s, int threads, std::vector<StageTime>* timings) const {
  const Impl& m = *impl_;
  threads = std::max(1, threads);
  std::string missing;
  if (!supports(req, &missing))
    throw Error("tasks " + missing + " are not in weights file " + m.source + " (it has: " +
                join(m.loaded) + ")");
  if (!rgb.data || rgb.c != 3 || rgb.h != m.H || rgb.w != m.W)
    throw Error("rgb input must be 3x" + std::to_string(m.H) + "x" + std::to_string(m.W) + ", got " +
                std::to_string(rgb.c) + "x" + std::to_string(rgb.h) + "x" + std::to_string(rgb.w));
  const bool need_spd = req.depth || req.ego;
  if (need_spd && (!sparse.data || sparse.c != 2 || sparse.h != m.sh || sparse.w != m.sw))
    throw Error("sparse input must be 2x" + std::to_string(m.sh) + "x" + std::to_string(m.sw) +
                ", got " + std::to_string(sparse.c) + "x" + std::to_string(sparse.h) + "x" +
                std::to_string(sparse.w));
  if (s.scratch.empty() || (m.rgb && s.e4.empty()))
    throw Error("Network2D::run: state was not made by this network's make_state()");
  s.computed.fill(false);
  s.ego_valid = false;
  const bool any = req.depth || req.seg || req.pose || req.ego;
  if (!any) return;
  StageTimer timer(timings);
  float* scratch = s.scratch.data();

  {
    auto t = timer.scope("backbone_rgb", m.backbone_rgb.gflop());
    m.backbone_rgb.run(rgb, s.c, s.rgb_work, scratch, threads);
    s.computed[kRgb] = true;
  }
  if (need_spd) {
    auto t = timer.scope("backbone_spd", m.backbone_spd.gflop());
    m.backbone_spd.run(sparse, s.s, s.spd_work, scratch, threads);
    s.computed[kSpd] = true;
  }
}

void Network2D::run_depth(const Net2DRequest& req, Network2DState& s, int threads,
                          std::vector<StageTime>* timings) const {
  const Impl& m = *impl_;
  threads = std::max(1, threads);
  if (!req.depth) return;
  if (!s.computed[kRgb] || !s.computed[kSpd])
    throw Error("Network2D::run_depth: no run_backbones() of this request before");
  StageTimer timer(timings);
  auto t = timer.scope("head_depth", m.head_depth.gflop());
  CHW disp{s.disp0.data(), 1, m.H, m.W}, depth{s.depth.data(), 1, m.H, m.W};
  const std::array<ConstCHW, 5> e{as_chw(s.cat[1]), as_chw(s.cat[2]), as_chw(s.cat[3]),
                                  as_chw(s.cat[4]), as_chw(s.e4)};
  m.head_depth.run(e, s.depth_work, disp, depth, s.depth_scratch, threads);
  s.computed[kDepth] = true;
}

void Network2D::run_heads(const Net2DRequest& req, Network2DState& s, int threads,
                          std::vector<StageTime>* timings) const {
  const Impl& m = *impl_;
  threads = std::max(1, threads);
  if (!(req.seg || req.pose || req.ego)) return;
  if (!s.computed[kRgb] || (req.ego && !s.computed[kSpd]))
    throw Error("Network2D::run_heads: no run_backbones() of this request before");
  StageTimer timer(timings);
  float* scratch = s.heads_scratch;
  if (req.seg || req.pose) {
    std::array<CHW, 4> p;
    for (int i = 0; i < 4; ++i) p[i] = as_chw(s.p[i]);
    {
      auto t = timer.scope("neck", m.bifpn.gflop());
      m.bifpn.run({s.c[1], s.c[2], s.c[3], s.c[4]}, p, s.neck_work, scratch, threads);
      s.computed[kNeck] = true;
    }
    if (req.seg) {
      auto t = timer.scope("head_seg", m.head_seg.gflop());
      m.head_seg.run({p[0], p[1], p[2], p[3]}, s.seg_work, as_chw(s.logits), as_chw(s.prob),
                     s.labels.data(), scratch, threads);
      s.computed[kSeg] = true;
    }
    if (req.pose) {
      std::array<CHW, PoseHead::kHeads> maps;
      for (int i = 0; i < PoseHead::kHeads; ++i) maps[i] = as_chw(s.pose_maps[i]);
      {
        auto t = timer.scope("head_pose", m.head_pose.gflop());
        m.head_pose.run(p[0], maps, s.pose_work, scratch, threads);
      }
      {
        auto t = timer.scope("pose_decode", 0.0);
        PoseHeadMaps hm{maps[PoseHead::HM], maps[PoseHead::WH],    maps[PoseHead::REG],
                        maps[PoseHead::HPS], maps[PoseHead::HM_HP], maps[PoseHead::HP_OFFSET]};
        m.decoder.decode(hm, s.decode_work, s.poses.data(), s.detections.data(), s.joint_scores.data());
      }
      s.computed[kPose] = true;
    }
  }
  if (req.ego) {
    auto t = timer.scope("head_egomotion", m.head_ego.gflop());
    s.computed[kEgoFeat] = true;
    s.ego_valid = m.head_ego.run(as_chw(s.e4), s.ego_work, s.ego_pose.data(), scratch, threads);
    s.computed[kEgo] = s.ego_valid;
  }
}

const Tensor* Network2D::depth(const Network2DState& s) {
  return s.computed[kDepth] ? &s.depth : nullptr;
}
const Tensor* Network2D::seg_prob(const Network2DState& s) {
  return s.computed[kSeg] ? &s.prob : nullptr;
}
const std::vector<uint8_t>* Network2D::labels(const Network2DState& s) {
  return s.computed[kSeg] ? &s.labels : nullptr;
}
const std::vector<PoseDetection>* Network2D::poses(const Network2DState& s) {
  return s.computed[kPose] ? &s.poses : nullptr;
}
bool Network2D::ego(const Network2DState& s, std::array<double, 6>& out) {
  if (!s.ego_valid) return false;
  for (int i = 0; i < 6; ++i) out[i] = s.ego_pose[i];
  return true;
}
void Network2D::reset_sequence(Network2DState& s) {
  EgoMotionHead::reset(s.ego_work);
  s.ego_valid = false;
}
void Network2D::copy_sequence(const Network2DState& s, std::vector<float>& out) {
  EgoMotionHead::copy_previous(s.ego_work, out);  // empty without an ego head (never planned)
}
bool Network2D::set_sequence(Network2DState& s, const std::vector<float>& features) {
  return EgoMotionHead::set_previous(s.ego_work, features);
}

const Tensor* Network2D::stage(const Network2DState& s, const std::string& name) {
  auto it = s.views.find(name);
  if (it == s.views.end() || !s.computed[it->second.group]) return nullptr;
  const StageView& v = it->second;
  Tensor& t = s.cache[name];
  t.resize(v.shape);
  if (v.data) {
    std::memcpy(t.data(), v.data, sizeof(float) * size_t(t.numel()));
  } else {  // labels
    for (int64_t i = 0; i < t.numel(); ++i) t[i] = float(s.labels[size_t(i)]);
  }
  return &t;
}

}  // namespace mmism
