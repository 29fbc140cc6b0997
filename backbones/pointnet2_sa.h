// PointNet++ set abstraction as VoteNet's PointnetSAModuleVotes (use_xyz, normalize_xyz, max
// pooling): FPS -> ball query -> [(xyz[idx] - centre) / r || features[idx]] -> shared MLP
// (3 ConvBNReLU layers) -> max over nsample.
//
// Layer 1 is split by linearity: W1 [g; f] = W1x g + W1f f. With many input features W1f f is
// computed once per input point (pf, N x c1) instead of once per (centre, slot), so grouping
// becomes a row gather of pf plus the 3-term xyz part; with a few (sa1's colour and height) it is
// recomputed per row from the raw features, the same bits without the scattered table reads; layers 2 and 3 run per block of centres in cache with the max-pool
// fused into layer 3. Same sums as the reference in a different order (float rounding only).
// Slots past a centre's hit count repeat its first hit (ball query), so only the distinct rows,
// rounded up to a tile of 8 with further repeats, go through the MLP: the max is unchanged.
// Threads: FPS is sequential, so instead of splitting it thread 0 runs it (FpsGrid) and
// publishes centres while thread 1 bins the points for the ball query and both compute pf in
// chunks; then every thread takes blocks of centres as soon as FPS has released them. A caller
// with other work for a thread can instead run the sequential start alone (run_sampling(), one
// thread, beside that work) and the rest on the team (run_grouping()).
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include <mmism/mmism.h>
#include "src/kernels/ball_query.h"
#include "src/kernels/fps_grid.h"
#include "src/kernels/point_linear.h"
#include "src/runtime/tensor.h"
#include "src/weights/weights_file.h"

namespace mmism {

struct SASpec {
  int npoint = 0;
  float radius = 0;
  int nsample = 0;
  int in_features = 0;  // feature channels of the input points (excluding xyz)
  int c1 = 0, c2 = 0, c3 = 0;
  int max_points = 0;   // input points plan() sizes the buffers for (an upper bound, below)
};

// Module protocol (CONTRIBUTING.md, "Adding a layer"), as the 2D modules with two differences:
// the input point count is a run() argument bounded by spec.max_points (fixed at construction;
// a larger n re-plans the Work once, which allocates), and the Work holds per-thread slots, so
// plan() takes the thread count they are sized for. run() with more threads uses that many.
// The Work owns all its buffers (no caller scratch, so no scratch_floats()).
class SetAbstraction {
 public:
  // Per-run buffers, planned for spec.max_points input points and `threads` threads.
  struct Work {
    std::vector<int32_t> inds;  // npoint
    Tensor new_xyz;             // npoint x 3
    std::vector<int32_t> ball;  // npoint x nsample
    Tensor pf;                  // max_points x c1_pad (1 x c1_pad without the table)
    Tensor row_feat, row_part;  // without the table, per thread: nsample x in_features raw
                                // features of a centre's rows, nsample x c1_pad their part
    Tensor pooled;              // npoint x c3_pad (the output features, point-major)
    Tensor h1, h2;              // per thread: block_rows x c1_pad, block_rows x c2_pad
    std::vector<int32_t> owner; // per thread: block_rows / 8 tile -> centre (in the block)
    Tensor fps_scratch;
    FpsGrid fps_grid;
    BallQueryGrid grid;         // its per-thread query scratch: `threads` slots
    std::vector<std::array<double, 4>> thread_ms;  // per thread: fps, ball query, grouping, mlp
    int threads = 1;            // thread slots planned
    int max_points = 0;         // input points planned
    // What run_sampling() did for the next run_grouping(): nothing, FPS and the grid, or also
    // every centre's ball query (new_xyz and ball filled).
    enum class Sampled { kNone, kCentres, kBalls } sampled = Sampled::kNone;
  };

  SetAbstraction() = default;
  // prefix: e.g. "backbone_pc.sa1" (keys prefix.mlp_module.layer{0,1,2}.conv/bn.bn);
  // timing_name names the StageTime entries ("" = prefix). Throws WeightsError naming a
  // missing or mis-shaped tensor, or an nsample that is not a multiple of 8.
  SetAbstraction(const WeightsFile& w, const std::string& prefix, const SASpec& spec,
                 const std::string& timing_name = "");

  const SASpec& spec() const { return spec_; }
  int out_ld() const { return l3_.out_padded(); }
  // Buffers for spec().max_points points and per-thread slots for max_threads threads.
  void plan(Work& work, int max_threads) const;
  // GFLOP of the shared MLP for n input points (layer 1's per-point part, layers 2-3 over
  // npoint x nsample rows; the 3-term xyz part of layer 1 is not counted); gflop() at
  // spec().max_points.
  double gflop(int n) const;
  double gflop() const { return gflop(spec_.max_points); }
  // xyz: n x 3 (stride xs), feat: n x in_features point-major (row stride ldf; unused when
  // in_features == 0). Results in work.inds / new_xyz / pooled. Timings: the timing name (wall,
  // gflop(n)) and "<last part>.{fps,ballq,group,mlp} cpu", e.g. "sa1.fps cpu": summed thread
  // time of FPS, ball query, grouping, MLP (overlapped with each other when threads > 1).
  void run(const float* xyz, int xs, int n, const float* feat, int64_t ldf, Work& work,
           int threads, std::vector<StageTime>* timings) const;
  // run() in two parts, the same bits: run_sampling() on the calling thread alone (FPS and the
  // ball query's grid; with `ball_query` also every centre's ball query), then run_grouping()
  // on `threads` with the same inputs (the rest). Timings: run_sampling() "<last part>.sampling"
  // (wall); run_grouping() the timing name (its own wall, gflop(n)) and the four " cpu" parts
  // of both. run_grouping() without a run_sampling() of this input before throws logic_error.
  void run_sampling(const float* xyz, int xs, int n, Work& work, bool ball_query,
                    std::vector<StageTime>* timings) const;
  void run_grouping(const float* xyz, int xs, int n, const float* feat, int64_t ldf, Work& work,
                    int threads, std::vector<StageTime>* timings) const;

 private:
  void plan_points(Work& work, int max_points, int max_threads) const;
  // The start of run() / run_sampling(): grows the plan for n points, clears the thread times.
  void begin(int n, Work& work) const;
  // Everything after what work.sampled says is done (all of it after none); the wall time
  // counts from t_start.
  void group(const float* xyz, int xs, int n, const float* feat, int64_t ldf, Work& work,
             int threads, double t_start, std::vector<StageTime>* timings) const;
  // new_xyz of centres [j0, j1) and their ball query (ball rows), with the grid's slot tid.
  void query_centres(const float* xyz, int xs, int j0, int j1, Work& work, int tid) const;
  // FPS (FpsGrid, or the plain scan for small sets) into work.inds, publishing to `ready`.
  void sample(const float* xyz, int xs, int n, Work& work, std::atomic<int>* ready) const;
  // The ball query's grid over the input points (ms[1] += its time).
  void build_grid(const float* xyz, int xs, int n, Work& work, double* ms) const;
  // Rows [r0, r1) of the per-point table pf, when the layer uses one (ms[3] += its time).
  void table_rows(const float* feat, int64_t ldf, int r0, int r1, Work& work, double* ms) const;
  // Ball query (unless `queried`: done by run_sampling()), grouping, layers 2-3 and pooling of
  // block `blk` of centres (FPS done for it); ms[1..3] += ball query, grouping, mlp.
  void process_block(const float* xyz, int xs, const float* feat, int64_t ldf, int blk, bool queried,
                     Work& work, int tid, double* ms) const;
  void gather_rows(const float* xyz, int xs, const float* feat, int64_t ldf, const float* centre,
                   const int32_t* ids, int nrows, Work& work, int tid, float* H1) const;
  // Blocks of centres: whole blocks of block_centres_, except that the last two blocks' worth
  // go in quarters, so the threads run out of work within a small block of each other.
  int num_blocks() const;
  void block_range(int b, int* j0, int* j1) const;
  // Layer 1's feature part from the per-point table pf (else per row from the raw features).
  bool uses_table() const { return table_; }
  SASpec spec_;
  std::string prefix_;
  std::string tnames_[6];  // wall, fps, ball_query, group, mlp, sampling (built once)
  PointLinear l1f_;              // in_features -> c1, no bias, no activation (the feature part)
  bool table_ = false;
  std::vector<float> w1x_;       // 3 x c1_pad (xyz part of layer 1, transposed)
  std::vector<float> b1_;        // c1_pad
  int c1_pad_ = 0;
  PointLinear l2_, l3_;
  int block_centres_ = 1;
};

}  // namespace mmism
