// mmism — indoor scene understanding from one ARKit frame (RGB + sparse LiDAR + K + pose):
// dense depth, ADE20K-150 labels, COCO-17 human poses and 3D object boxes from shared backbones.
//
//   auto model = mmism::Model::load("mmism.safetensors", {});     // immutable, share freely
//   auto state = model->new_state();                               // one per thread / stream
//   mmism::Frame f;  f.rgb = rgb; f.depth = lidar; f.fx = ...; f.has_pose = true; ...
//   mmism::Result r;                                               // reuse it: no allocation
//   model->run(f, mmism::Task::Depth | mmism::Task::Det, *state, r);  // after the first frame
//   // r.depth (metres, 192x256), r.labels, r.people, r.boxes (world frame), r.timings
//
// Only standard headers here: no Eigen, OpenCV or PCL leaks into an app that includes this.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <mmism/version.h>

namespace mmism {

// The library's version, "MAJOR.MINOR.PATCH" (compare with MMISM_VERSION_STRING of the headers).
MMISM_API const char* version();

// Thrown for bad input to the API (wrong sizes, tasks missing from the weights file, ...).
class MMISM_API Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One output of the model. The values are the bits of the C API's MMISM_TASK_* masks.
enum class Task : uint32_t { Depth = 1u << 0, Seg = 1u << 1, Pose = 1u << 2, Det = 1u << 3, Ego = 1u << 4 };

// A set of tasks: `Task::Depth | Task::Seg`, `Tasks::parse("depth,seg")`, `t.has(Task::Det)`.
class MMISM_API Tasks {
 public:
  constexpr Tasks() = default;
  constexpr Tasks(Task t) : bits_(static_cast<uint32_t>(t)) {}  // NOLINT: a task is a set of one
  // Bits outside the five tasks are dropped.
  static constexpr Tasks from_bits(uint32_t bits) { return Tasks(bits & kAllBits); }
  static constexpr Tasks all() { return Tasks(kAllBits); }
  // "depth,seg,pose,det,ego" (any subset, any order, case and spaces ignored; "all" = every
  // task). Throws Error naming an unknown or missing item.
  static Tasks parse(const std::string& list);
  std::string str() const;  // "depth,seg,..." in that fixed order; "" for no task

  constexpr uint32_t bits() const { return bits_; }
  constexpr bool has(Task t) const { return (bits_ & static_cast<uint32_t>(t)) != 0; }
  constexpr bool any() const { return bits_ != 0; }
  constexpr Tasks without(Tasks other) const { return Tasks(bits_ & ~other.bits_); }
  constexpr Tasks operator|(Tasks o) const { return Tasks(bits_ | o.bits_); }
  constexpr Tasks operator&(Tasks o) const { return Tasks(bits_ & o.bits_); }
  Tasks& operator|=(Tasks o) { bits_ |= o.bits_; return *this; }
  constexpr bool operator==(Tasks o) const { return bits_ == o.bits_; }
  constexpr bool operator!=(Tasks o) const { return bits_ != o.bits_; }

 private:
  static constexpr uint32_t kAllBits = 0x1f;
  constexpr explicit Tasks(uint32_t bits) : bits_(bits) {}
  uint32_t bits_ = 0;
};
constexpr Tasks operator|(Task a, Task b) { return Tasks(a) | Tasks(b); }

enum class LogLevel { Debug, Info, Warn, Error };
using LogCallback = std::function<void(LogLevel, const std::string&)>;
// Called by Model::run between its parts with the part just finished ("network2d.front": the
// trunk, the sparse backbone and the depth head; "network2d": all of the 2D network;
// "detector3d") and the fraction of the frame done (0..1]. One more part comes first in a
// two-thread frame with det and another 2D task: "network2d.lanes" (0.15), the backbones are
// done and the rest of the 2D network runs in two one-thread lanes (the 2D heads beside the
// depth head and the 3D branch's start), in which the threads wait for no barrier of each other
// until "network2d" (mmism run starts its I/O there); "network2d.front" then follows the lanes.
// Return false to abort the run: run() then throws mmism::Error("run: aborted ...").
// Called on the thread that calls run().
using ProgressCallback = std::function<bool(const std::string& part, double fraction)>;

struct Options {
  int threads = 0;            // 0 = std::thread::hardware_concurrency(); honoured by every kernel
  // Run a frame on one thread instead while that is measured to be faster than the whole team
  // (another process holding a core), and return to the team when not; outputs do not depend
  // on the thread count. Per State: State::set_adaptive_threads.
  bool adapt_threads = true;
  LogCallback log;            // optional; nothing is printed without it
  ProgressCallback progress;  // optional
  // Model::load refuses a config whose run needs more than this (estimated; 0 = no limit).
  int64_t memory_limit_mb = 4096;
};

// One input frame. Images are row-major; rgb is interleaved 8-bit RGB of width x height, which
// must equal the model input (256x192; the CLI resizes other sizes and scales K).
struct Frame {
  const uint8_t* rgb = nullptr;
  int width = 256, height = 192;
  // Sparse LiDAR: either a full-resolution depth map in metres (width x height; 0, NaN,
  // negative or > max_depth = missing), sub-sampled to the 64x48 grid as docs/model.md §0 ...
  const float* depth = nullptr;
  // ... or the 48x64 grid directly (metres). Exactly one of depth / sparse_grid.
  const float* sparse_grid = nullptr;
  float fx = 0, fy = 0, cx = 0, cy = 0;  // intrinsics of the width x height image
  bool has_pose = false;
  std::array<double, 16> pose{};  // camera->world, row-major 4x4
  double timestamp = 0;
  // Optional: an (N, 3+d) point array fed straight to the 3D branch (parity checks).
  const float* points = nullptr;
  int num_points = 0;
};

struct Keypoint { float x = 0, y = 0, score = 0; };
struct Person {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // box in input pixels
  float score = 0;
  std::array<Keypoint, 17> keypoints{};
};

struct Box3D {
  int label = 0;             // index into Model::det_class_names()
  float score = 0;           // objectness
  // Upright frame (docs/model.md §8.2): centre, size (dx, dy, dz), CCW heading about +z.
  std::array<float, 3> center{}, size{};
  float heading = 0;
  // World frame, ARKitScenes annotation form: centroid, axes as rows of R, full lengths.
  std::array<double, 3> centroid{};
  std::array<double, 9> axes{};
  std::array<double, 3> lengths{};
};

// One timed part of a frame. name: the stage ("backbone_rgb", "backbone_pc.sa1", ...), or a
// part of one ending in " cpu" (summed thread time, overlapped with the others); ms: its wall
// time; gflop: its nominal work (0 for parts without FLOPs; work the kernels skip with the same
// result still counts). lane 0: the stage ran on the frame's whole team. Lanes 1 and 2 ran side
// by side, one thread each (at two threads the 2D heads, lane 1, beside the depth head and the
// start of the 3D branch, lane 2): their ms overlap in time, so the frame's "total" is less
// than the sum of the stages.
struct StageTime { std::string name; double ms = 0; double gflop = 0; int lane = 0; };

struct Result {
  int width = 0, height = 0;
  std::vector<float> depth;       // metres, height x width (task depth or det)
  std::vector<uint8_t> labels;    // class index, height x width (task seg)
  std::vector<Person> people;     // task pose, score-sorted, above the config threshold
  std::vector<Box3D> boxes;       // task det
  bool has_ego = false;           // task ego: motion from the previous frame of this State
  std::array<double, 6> ego{};    // axis-angle (3), translation (3) of T_{t-1 -> t}
  std::vector<StageTime> timings;
  int threads = 0;                // the team the frame ran on (Options::adapt_threads)
};

class State;  // per-run buffers and the previous frame's ego-motion features
namespace detail { struct Access; }  // the library's own way to Model's and State's insides

class MMISM_API Model {
 public:
  static std::shared_ptr<const Model> load(const std::string& path, const Options& opts = {});
  static std::shared_ptr<const Model> load_from_memory(const void* data, size_t size,
                                                       const Options& opts = {},
                                                       const std::string& name = "<memory>");
  ~Model();

  Tasks available_tasks() const;
  const std::vector<std::string>& seg_class_names() const;
  const std::vector<std::string>& det_class_names() const;
  int input_width() const;
  int input_height() const;
  float max_depth() const;
  int point_feature_dim() const;  // d of Frame::points' (N, 3+d) rows
  std::string config_json() const;
  std::string checksum() const;  // FNV-1a 64 of the weights file, 16 hex digits
  bool random_init() const;      // metadata "random_init" is "true": random, untrained weights
  const std::string& source() const;  // the path (or name) the model was loaded from
  int threads() const;                // resolved Options.threads

  std::unique_ptr<State> new_state() const;
  // Fills `out`, reusing its buffers: once a Result has seen a frame, running the same tasks
  // again allocates nothing. Fields of tasks not requested are emptied. Throws Error for tasks
  // the file lacks or malformed frames (`out` is then unspecified). Thread-safe for distinct
  // States.
  void run(const Frame& frame, Tasks tasks, State& state, Result& out) const;
  // The same, returning a fresh Result (allocates it on every call).
  Result run(const Frame& frame, Tasks tasks, State& state) const;

 private:
  struct Impl;
  friend struct detail::Access;
  explicit Model(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class MMISM_API State {
 public:
  ~State();
  void reset();  // forget the previous frame (ego-motion restarts)
  // What a State carries from one frame to the next is only the last frame's ego-motion
  // features. Copied out of the State that ran frame t and into another, they let that one run
  // frame t+1 with ego-motion, so the frames of one video can run on two States at once (`mmism
  // run` does; docs/interfaces.md). copy_sequence_to leaves `out` empty when there is nothing
  // (no frame yet, reset, or weights without ego-motion). The features are final once the 2D
  // part of a frame is done, so it may also be called from Options::progress when "network2d"
  // is reported, on the thread running that frame (and only there, while the frame runs).
  void copy_sequence_to(std::vector<float>& out) const;
  // Takes what copy_sequence_to gave (empty: as reset()). Throws Error if it does not fit the
  // model (another Model's features, or a wrong size).
  void set_sequence(const std::vector<float>& features);
  // Threads for runs with this State (0 = the Model's Options.threads). Lets one Model serve
  // streams with different thread budgets (and `mmism bench` compare 1 and N threads).
  void set_threads(int threads);
  // Overrides Options::adapt_threads for this State (false: always the full team).
  void set_adaptive_threads(bool on);
  // Any stage tensor of the last run by its `mmism dump` name; false if not computed.
  // Besides the stage names of docs/interfaces.md: input.rgb (H x W x 3, the uint8 values),
  // input.sparse (1 x 2 x 48 x 64), input.K (fx, fy, cx, cy), input.pose (4 x 4, camera->world;
  // only when the frame had one).
  bool tensor(const std::string& name, std::vector<float>& data, std::vector<int64_t>& shape) const;

 private:
  struct Impl;
  friend class Model;  // Model::new_state makes States; Model::run uses their buffers
  friend struct detail::Access;
  explicit State(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mmism
