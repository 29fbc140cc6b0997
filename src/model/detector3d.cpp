// The 3D branch end to end (docs/model.md §8, reference tools/mmism_ref/det3d.py).
#include "src/model/detector3d.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "backbones/pointnet2_backbone.h"
#include "heads/box_nms.h"
#include "heads/box_points.h"
#include "heads/fusion_semantic.h"
#include "heads/proposal_decode.h"
#include "heads/proposal_module.h"
#include "heads/vote_module.h"
#include "src/geometry/backproject.h"
#include "src/geometry/box_world.h"
#include "src/geometry/point_features.h"
#include "src/geometry/point_sampling.h"
#include "src/geometry/upright_frame.h"
#include "src/runtime/parallel.h"
#include "src/runtime/stage_timer.h"

namespace mmism {
namespace {

// Stage tensors materialised on request from the point-major run buffers (so run() pays
// nothing for them); names as `mmism dump` / det3d.py.
enum StageId {
  kSaXyz0, kSaInds0 = kSaXyz0 + 4, kSaFeat0 = kSaInds0 + 4, kFp2 = kSaFeat0 + 4, kFusion,
  kVoteXyz, kVoteFeat, kScores, kAggXyz, kAggInds, kPropBoxes, kPropCounts, kBoxes, kNumStages
};

std::string stage_name(int id) {
  if (id < kSaInds0) return "backbone_pc.sa" + std::to_string(id - kSaXyz0 + 1) + "_xyz";
  if (id < kSaFeat0) return "backbone_pc.sa" + std::to_string(id - kSaInds0 + 1) + "_inds";
  if (id < kFp2) return "backbone_pc.sa" + std::to_string(id - kSaFeat0 + 1) + "_features";
  switch (id) {
    case kFp2: return "backbone_pc.fp2_features";
    case kFusion: return "fusion.features";
    case kVoteXyz: return "vgen.vote_xyz";
    case kVoteFeat: return "vgen.vote_features";
    case kScores: return "pnet.scores";
    case kAggXyz: return "pnet.aggregated_xyz";
    case kAggInds: return "pnet.aggregated_inds";
    case kPropBoxes: return "det.proposal_boxes";
    case kPropCounts: return "det.proposal_counts";
    case kBoxes: return "det.boxes";
    default: return "";
  }
}

double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool all_finite(const float* p, int64_t n) {
  for (int64_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) return false;
  return true;
}

// rows x cols point-major (row stride ld) -> cols x rows.
void transpose_into(const float* src, int rows, int cols, int64_t ld, Tensor& dst) {
  dst.resize({cols, rows});
  float* d = dst.data();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) d[int64_t(c) * rows + r] = src[int64_t(r) * ld + c];
}

// t.resize({rows, cols}) through a reused Shape: no temporary vector, so no allocation while
// the capacity suffices.
void set_rows(Tensor& t, int64_t rows, int64_t cols, Shape& shape) {
  shape.assign({rows, cols});
  t.resize(shape);
}

void copy_rows(const float* src, int rows, int cols, int64_t ld, Tensor& dst) {
  dst.resize({rows, cols});
  for (int r = 0; r < rows; ++r) std::memcpy(dst.data() + int64_t(r) * cols, src + int64_t(r) * ld, sizeof(float) * cols);
}

void ints_into(const int32_t* src, int n, Tensor& dst) {
  dst.resize({n});
  for (int i = 0; i < n; ++i) dst[i] = float(src[i]);
}

void box_row(const DecodedProposal& p, float* row) {
  for (int k = 0; k < 3; ++k) row[k] = float(p.box.center[k]);
  for (int k = 0; k < 3; ++k) row[3 + k] = float(p.box.size[k]);
  row[6] = float(p.box.heading);
  row[7] = float(p.label);
  row[8] = float(p.objectness);
}

}  // namespace

struct Detector3D::Impl {
  Config cfg;
  int feat_dim = 4;
  bool fusion_on = true;
  int nh = 12, ns = 17, nc = 17;
  Pointnet2Backbone backbone;
  SemanticFusion fusion;
  VotingModule vgen;
  ProposalModule pnet;
};

class Detector3DState {
 public:
  int threads = 1;
  std::vector<std::array<double, 4>> thread_ms;  // per thread: fp2 interpolate, fp2 mlp, fusion, vgen
  // sampling
  std::vector<int32_t> valid, sample;
  std::vector<double> pct_scratch;
  Tensor points;  // n x (3 + d)
  Shape shape2{0, 0};  // reused for resizing points
  int n = 0;
  int sa_done = 0;          // SA layers run_front() ran
  bool next_sampled = false;  // and the sequential start of the next (Det3DFront::sample_next)
  bool front_done = false;  // run_front() ran since the last run_rest()
  bool net_ran = false;
  UprightFrame frame;
  // network
  Pointnet2Backbone::Work bb;
  SemanticFusion::Work fu;
  VotingModule::Work vw;
  ProposalModule::Work pw;
  const float* seed_feat = nullptr;
  int64_t seed_ld = 0;
  // decoding
  std::vector<DecodedProposal> props;
  std::vector<int> counts, cand, keep, order;
  std::vector<char> suppressed;
  std::vector<double> bounds;
  BoxPointCounter counter;
  std::vector<Box3D> boxes;
  // lazily materialised stage tensors
  mutable Tensor stage_t[kNumStages];
  mutable bool stage_ok[kNumStages] = {};
  const Detector3D* owner = nullptr;  // the detector that planned this state
};

Detector3D::Detector3D(const WeightsFile& w, const Config& cfg) : impl_(new Impl) {
  Impl& m = *impl_;
  m.cfg = cfg;
  m.feat_dim = cfg.point_feature_dim();
  m.fusion_on = cfg.semantic_fusion;
  m.nh = cfg.num_heading_bin;
  m.ns = int(cfg.det_mean_sizes.size());
  m.nc = int(cfg.det_class_names.size());
  if (cfg.num_points <= 0 || m.nh <= 0 || m.ns <= 0 || m.nc <= 0 || cfg.num_proposal <= 0)
    throw WeightsError(w.source() + ": config: det needs num_points, num_heading_bin, num_proposal, "
                       "det_mean_sizes and det_class_names to be non-empty / positive");
  m.backbone = Pointnet2Backbone(w, "backbone_pc", m.feat_dim, cfg.num_points);
  const int seed_c = m.backbone.seed_c(), S = m.backbone.num_seeds();
  if (m.fusion_on) {
    // The class count of the fused semantics comes from the fusion weight: [256, 256 + C, 1].
    const TensorEntry& e = w.entry("fusion.conv.weight");
    if (e.shape.size() < 2 || e.shape[1] <= seed_c)
      throw WeightsError(w.source() + ": tensor fusion.conv.weight has shape " + shape_str(e.shape) +
                         ", expected [" + std::to_string(seed_c) + ", " + std::to_string(seed_c) + " + classes, 1]");
    m.fusion = SemanticFusion(w, "fusion", seed_c, int(e.shape[1]) - seed_c, S);
  }
  m.vgen = VotingModule(w, "vgen", seed_c, S);
  m.pnet = ProposalModule(w, "pnet", seed_c, cfg.num_proposal, proposal_channels(m.nh, m.ns, m.nc), S);
}

Detector3D::~Detector3D() = default;

std::unique_ptr<Detector3DState> Detector3D::make_state() const {
  return make_state(int(std::max(1u, std::min(64u, std::thread::hardware_concurrency()))));
}

std::unique_ptr<Detector3DState> Detector3D::make_state(int max_threads) const {
  const Impl& m = *impl_;
  auto s = std::make_unique<Detector3DState>();
  s->owner = this;
  s->threads = std::max(1, max_threads);
  s->thread_ms.assign(size_t(s->threads), {});
  const int N = m.cfg.num_points;
  const int HW = m.cfg.input_height * m.cfg.input_width;
  s->valid.assign(HW, 0);
  s->sample.assign(N, 0);
  s->pct_scratch.assign(N, 0.0);
  s->points.resize({N, 3 + m.feat_dim});
  s->points.fill(0.f);
  m.backbone.plan(s->bb, s->threads);
  if (m.fusion_on) m.fusion.plan(s->fu);
  m.vgen.plan(s->vw);
  m.pnet.plan(s->pw, s->threads);
  const int P = m.pnet.num_proposal();
  s->props.assign(P, DecodedProposal{});
  s->counts.assign(P, 0);
  s->cand.reserve(P);
  s->keep.reserve(P);
  s->order.reserve(P);
  s->suppressed.reserve(P);
  s->bounds.reserve(size_t(P) * 6);
  s->boxes.reserve(P);
  s->counter.reserve(N);
  return s;
}

void Detector3D::run(const Det3DInput& in, Detector3DState& s, int threads,
                     std::vector<StageTime>* timings) const {
  run_front(in, s, Det3DFront{}, threads, timings);
  run_rest(in, s, threads, timings);
}

void Detector3D::run_front(const Det3DInput& in, Detector3DState& s, const Det3DFront& front,
                           int threads, std::vector<StageTime>* timings) const {
  const Impl& m = *impl_;
  const Config& cfg = m.cfg;
  if (s.owner != this) throw Error("det3d: state was made by a different Detector3D");
  threads = std::max(1, std::min(threads, s.threads));
  StageTimer timer(timings);
  const int dim = 3 + m.feat_dim;
  for (bool& ok : s.stage_ok) ok = false;
  s.boxes.clear();
  s.net_ran = false;
  s.front_done = false;
  s.next_sampled = false;
  s.n = 0;

  // ---- validation (bad input is an Error naming the problem, never a crash); seg_prob is
  // checked by run_rest(), which is the first to read it.
  if (in.has_pose)
    for (double v : in.pose)
      if (!std::isfinite(v)) throw Error("det3d: pose has non-finite values");
  s.frame = UprightFrame::from_pose(in.has_pose, in.pose);
  const PinholeK K{in.fx, in.fy, in.cx, in.cy};
  const bool need_k = !in.points || m.fusion_on;
  if (need_k && !(std::isfinite(K.fx) && std::isfinite(K.fy) && std::isfinite(K.cx) &&
                  std::isfinite(K.cy) && K.fx != 0 && K.fy != 0))
    throw Error("det3d: intrinsics fx, fy, cx, cy must be finite with fx, fy != 0");

  // ---- steps 1-4: points
  {
    auto t = timer.scope("det.sampling");
    if (in.points) {
      if (in.num_points < 0) throw Error("det3d points: negative num_points");
      if (!all_finite(in.points, int64_t(in.num_points) * dim)) throw Error("det3d points: non-finite values");
      set_rows(s.points, in.num_points, dim, s.shape2);  // grows only past the planned num_points
      if (in.num_points) std::memcpy(s.points.data(), in.points, sizeof(float) * in.num_points * dim);
      s.n = in.num_points;
    } else {
      if (!in.depth.data || in.depth.c != 1 || in.depth.h <= 0 || in.depth.w <= 0)
        throw Error("det3d: depth must be a 1 x H x W map");
      if (cfg.use_color && !in.rgb) throw Error("det3d: use_color needs the RGB image");
      const int H = in.depth.h, W = in.depth.w;
      if (int(s.valid.size()) < H * W) s.valid.resize(H * W);
      const int M = valid_pixels(in.depth.data, H, W, cfg.min_depth, cfg.max_depth, s.valid.data());
      const int N = M > 0 ? cfg.num_points : 0;
      set_rows(s.points, N, dim, s.shape2);
      if (N > 0) {
        sample_pixels(s.valid.data(), M, N, s.sample.data());
        float* P = s.points.data();
        backproject_upright(in.depth.data, W, s.sample.data(), N, K, s.frame, P, dim);
        int col = 3;
        if (cfg.use_color) {
          colour_features(in.rgb, s.sample.data(), N, P + col, dim);
          col += 3;
        }
        if (cfg.use_height) {
          const double p = numpy_percentile(P + 2, N, dim, 0.99, s.pct_scratch.data());
          height_features(P + 2, dim, N, p, P + col, dim);
        }
      }
      s.n = N;
    }
  }
  s.sa_done = s.n > 0 ? std::max(0, std::min(front.sa_layers, 4)) : 0;
  m.backbone.run_sa(0, s.sa_done, s.points.data(), s.n, s.bb, threads, timings);
  if (front.sample_next && s.n > 0 && s.sa_done < 4) {
    m.backbone.run_sa_sampling(s.sa_done, s.points.data(), s.n, s.bb, front.ball_query, timings);
    s.next_sampled = true;
  }
  s.front_done = true;
}

void Detector3D::run_rest(const Det3DInput& in, Detector3DState& s, int threads,
                          std::vector<StageTime>* timings) const {
  const Impl& m = *impl_;
  const Config& cfg = m.cfg;
  if (s.owner != this) throw Error("det3d: state was made by a different Detector3D");
  if (!s.front_done) throw Error("det3d: run_rest() without a run_front() of this frame");
  s.front_done = false;
  threads = std::max(1, std::min(threads, s.threads));
  StageTimer timer(timings);
  const int dim = 3 + m.feat_dim;
  const PinholeK K{in.fx, in.fy, in.cx, in.cy};
  if (m.fusion_on && (!in.seg_prob.data || in.seg_prob.c != m.fusion.sem_c() || in.seg_prob.h <= 0 ||
                      in.seg_prob.w <= 0))
    throw Error("det3d: semantic_fusion needs seg_prob with " + std::to_string(m.fusion.sem_c()) +
                " channels (got " + std::to_string(in.seg_prob.c) + ")");
  if (s.n == 0) return;  // no valid points: no boxes, only det.points (0 rows) and det.boxes

  // ---- steps 5-8: network
  const int n = s.n;
  m.backbone.run_sa(s.sa_done, 4, s.points.data(), n, s.bb, threads, timings, s.next_sampled);
  m.backbone.run_fp1(s.bb, threads, timings);
  const int S = m.backbone.num_seeds();
  const float* seed_xyz = Pointnet2Backbone::seed_xyz(s.bb);
  const float* fp2 = Pointnet2Backbone::seed_features(s.bb);
  const int64_t fp2_ld = m.backbone.seed_ld();
  s.seed_feat = m.fusion_on ? s.fu.out.data() : fp2;
  s.seed_ld = m.fusion_on ? m.fusion.out_ld() : fp2_ld;
  {
    // fp2, fusion and voting are row-local per seed: one pass per block of seeds, one thread
    // team, no barrier between the three stages.
    const double t0 = now_ms();
    m.backbone.fp2_prepare(s.bb);
    // One block of rows per thread: the layers' weights (up to 512 KiB) are reused over as
    // many rows as possible (smaller blocks stream them from L2 once per block).
    const int nt = std::max(1, std::min(threads, S / 64));
    const int kRows = ((S + nt - 1) / nt + 7) / 8 * 8;
    const int nblocks = (S + kRows - 1) / kRows;
    auto& ms = s.thread_ms;
    std::fill(ms.begin(), ms.end(), std::array<double, 4>{});
    // kern::parallel, not an omp pragma: a one-thread region would make libgomp allocate.
    kern::parallel(nt, [&](int tid, int team) {
      double* my = ms[tid].data();
      for (int b = tid; b < nblocks; b += team) {
        const int r0 = b * kRows, r1 = std::min(S, r0 + kRows);
        m.backbone.fp2_rows(s.bb, r0, r1, my);  // my[0] interpolate, my[1] mlp
        if (m.fusion_on) m.fusion.run_rows(seed_xyz, fp2, fp2_ld, in.seg_prob, K, s.frame, s.fu, r0, r1, my + 2);
        m.vgen.run_rows(seed_xyz, s.seed_feat, s.seed_ld, s.vw, r0, r1, my + 3);
      }
    });
    if (timings) {
      double sum[4] = {0, 0, 0, 0};
      for (int t = 0; t < nt; ++t)
        for (int k = 0; k < 4; ++k) sum[k] += ms[t][k];
      const double gf_fp2 = m.backbone.fp(1).gflop();
      const double gf_heads = (m.fusion_on ? m.fusion.gflop() : 0.0) + m.vgen.gflop();
      static const std::string kTail = "fp2+fusion+vgen", kFp2 = "fp2 cpu",
                               kHeads = "fusion+vgen cpu";  // built once: run() allocates nothing
      timings->push_back({kTail, now_ms() - t0, gf_fp2 + gf_heads});
      timings->push_back({kFp2, sum[0] + sum[1], gf_fp2});
      timings->push_back({kHeads, sum[2] + sum[3], gf_heads});
    }
  }
  m.pnet.run_aggregation(s.vw.xyz.data(), s.vw.feat.data(), m.vgen.feat_ld(), s.pw, threads, timings);
  // The proposal MLP runs on one thread (a team costs more than its ~25 MFLOP); a second
  // thread meanwhile builds the box counter's grid over the points, which needs only them.
  bool counter_built = false;
  kern::parallel(threads > 1 ? 2 : 1, [&](int t, int) {
    if (t == 0) {
      m.pnet.run_mlp(s.pw, timings);
    } else {
      s.counter.build(s.points.data(), dim, n);
      counter_built = true;
    }
  });
  s.net_ran = true;

  // ---- step 9: decoding, point counts, NMS, world boxes
  const int P = m.pnet.num_proposal();
  {
    auto t = timer.scope("det.decode");
    decode_proposals(s.pw.scores.data(), m.pnet.scores_ld(), s.pw.agg.new_xyz.data(), P, m.nh,
                     cfg.det_mean_sizes, m.nc, s.props.data());
    if (!counter_built) s.counter.build(s.points.data(), dim, n);
    // float64 of the float32 config thresholds, as det3d.py.
    const double obj_thr = double(cfg.det_objectness_threshold);
    s.cand.clear();
    for (int i = 0; i < P; ++i) {
      // Only boxes that pass objectness need counting, and only up to the minimum.
      s.counts[i] = s.props[i].objectness > obj_thr ? s.counter.count(s.props[i].box, cfg.det_min_points_in_box) : 0;
      if (s.counts[i] >= cfg.det_min_points_in_box && s.props[i].objectness > obj_thr) s.cand.push_back(i);
    }
  }
  {
    auto t = timer.scope("det.nms");
    nms_same_class(s.props.data(), s.cand, double(cfg.det_nms_iou), s.keep, s.order, s.suppressed, s.bounds);
    for (int i : s.keep) {
      const DecodedProposal& p = s.props[i];
      Box3D b;
      b.label = p.label;
      b.score = float(p.objectness);
      for (int k = 0; k < 3; ++k) b.center[k] = float(p.box.center[k]), b.size[k] = float(p.box.size[k]);
      b.heading = float(p.box.heading);
      const WorldBox wb = box_to_world(p.box, s.frame);
      b.centroid = wb.centroid;
      b.axes = wb.axes;
      b.lengths = wb.lengths;
      s.boxes.push_back(b);
    }
  }
}

const std::vector<Box3D>& Detector3D::boxes(const Detector3DState& s) { return s.boxes; }

const Tensor* Detector3D::stage(const Detector3DState& s, const std::string& name) {
  if (name == "det.points") return &s.points;
  int id = -1;
  for (int i = 0; i < kNumStages; ++i)
    if (stage_name(i) == name) id = i;
  if (id < 0) return nullptr;
  Tensor& t = s.stage_t[id];
  if (s.stage_ok[id]) return &t;
  const Impl& m = *s.owner->impl_;
  if (id == kBoxes) {  // present even without points
    const int K = int(s.keep.size());
    t.resize({K, 9});
    if (s.net_ran)
      for (int r = 0; r < K; ++r) box_row(s.props[s.keep[r]], t.data() + r * 9);
    else
      t.resize({0, 9});
    s.stage_ok[id] = true;
    return &t;
  }
  if (!s.net_ran) return nullptr;
  if (id == kFusion && !m.fusion_on) return nullptr;
  const int P = m.pnet.num_proposal();
  if (id >= kSaXyz0 && id < kSaInds0) {
    const int k = id - kSaXyz0;
    copy_rows(s.bb.sa[k].new_xyz.data(), m.backbone.sa(k).spec().npoint, 3, 3, t);
  } else if (id < kSaFeat0) {
    const int k = id - kSaInds0;
    ints_into(s.bb.sa[k].inds.data(), m.backbone.sa(k).spec().npoint, t);
  } else if (id < kFp2) {
    const int k = id - kSaFeat0;
    transpose_into(s.bb.sa[k].pooled.data(), m.backbone.sa(k).spec().npoint, m.backbone.sa(k).spec().c3,
                   m.backbone.sa(k).out_ld(), t);
  } else {
    switch (id) {
      case kFp2:
        transpose_into(s.bb.fp[1].out.data(), m.backbone.num_seeds(), m.backbone.seed_c(), m.backbone.seed_ld(), t);
        break;
      case kFusion:
        transpose_into(s.fu.out.data(), m.backbone.num_seeds(), m.backbone.seed_c(), m.fusion.out_ld(), t);
        break;
      case kVoteXyz: copy_rows(s.vw.xyz.data(), m.backbone.num_seeds(), 3, 3, t); break;
      case kVoteFeat:
        transpose_into(s.vw.feat.data(), m.backbone.num_seeds(), m.vgen.c(), m.vgen.feat_ld(), t);
        break;
      case kScores: copy_rows(s.pw.scores.data(), P, m.pnet.num_channels(), m.pnet.scores_ld(), t); break;
      case kAggXyz: copy_rows(s.pw.agg.new_xyz.data(), P, 3, 3, t); break;
      case kAggInds: ints_into(s.pw.agg.inds.data(), P, t); break;
      case kPropBoxes:
        t.resize({P, 9});
        for (int r = 0; r < P; ++r) box_row(s.props[r], t.data() + r * 9);
        break;
      case kPropCounts:
        // Counted only for boxes above the objectness threshold and only up to
        // det_min_points_in_box (all the filter needs): min(count, cap), 0 below threshold.
        t.resize({P});
        for (int r = 0; r < P; ++r) t[r] = float(s.counts[r]);
        break;
      default: return nullptr;
    }
  }
  s.stage_ok[id] = true;
  return &t;
}

}  // namespace mmism

// Declared in detector3d.h so owners of a unique_ptr<Detector3DState> can destroy it where the
// type is incomplete.
void std::default_delete<mmism::Detector3DState>::operator()(mmism::Detector3DState* p) const { delete p; }
