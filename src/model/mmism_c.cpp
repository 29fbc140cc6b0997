// The C API (include/mmism/mmism_c.h): each handle wraps its C++ object; each call catches
// every exception, keeps its message for mmism_last_error() and returns a status instead.
#include <mmism/mmism_c.h>

#include <algorithm>
#include <functional>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include <mmism/mmism.h>

struct mmism_model { std::shared_ptr<const mmism::Model> model; };
struct mmism_state { const mmism_model* owner = nullptr; std::unique_ptr<mmism::State> state; };
struct mmism_result { mmism::Result result; };

// The C enums are the C++ ones, value for value (the calls below convert by casting).
static_assert(mmism::Tasks(mmism::Task::Depth).bits() == MMISM_TASK_DEPTH &&
              mmism::Tasks(mmism::Task::Seg).bits() == MMISM_TASK_SEG &&
              mmism::Tasks(mmism::Task::Pose).bits() == MMISM_TASK_POSE &&
              mmism::Tasks(mmism::Task::Det).bits() == MMISM_TASK_DET &&
              mmism::Tasks(mmism::Task::Ego).bits() == MMISM_TASK_EGO &&
              mmism::Tasks::all().bits() == MMISM_TASK_ALL);
static_assert(int(mmism::LogLevel::Debug) == MMISM_LOG_DEBUG && int(mmism::LogLevel::Info) == MMISM_LOG_INFO &&
              int(mmism::LogLevel::Warn) == MMISM_LOG_WARN && int(mmism::LogLevel::Error) == MMISM_LOG_ERROR);

namespace {

thread_local std::string t_last_error;
// Set by the progress wrapper when the app's callback asks to stop the run on this thread.
thread_local bool t_aborted = false;

mmism_status fail(mmism_status status, const std::string& message) {
  t_last_error = message;
  return status;
}

// Runs `body`, mapping exceptions to statuses; `error_status` is what an mmism::Error means here.
template <class F>
mmism_status guarded(mmism_status error_status, F&& body) {
  try {
    body();
    return MMISM_OK;
  } catch (const mmism::Error& e) {
    return fail(error_status, e.what());
  } catch (const std::bad_alloc&) {
    return fail(MMISM_ERROR_OUT_OF_MEMORY, "out of memory");
  } catch (const std::exception& e) {
    return fail(MMISM_ERROR_INTERNAL, e.what());
  } catch (...) {
    return fail(MMISM_ERROR_INTERNAL, "unknown exception");
  }
}

mmism::Options to_options(const mmism_options* c) {
  mmism::Options o;
  if (!c) return o;
  o.threads = c->threads;
  o.adapt_threads = c->fixed_threads == 0;
  if (c->log) {
    mmism_log_fn fn = c->log;
    void* user = c->log_user_data;
    o.log = [fn, user](mmism::LogLevel level, const std::string& msg) {
      fn(user, static_cast<mmism_log_level>(level), msg.c_str());
    };
  }
  if (c->progress) {
    mmism_progress_fn fn = c->progress;
    void* user = c->progress_user_data;
    o.progress = [fn, user](const std::string& part, double fraction) {
      const bool go_on = fn(user, part.c_str(), fraction) != 0;
      if (!go_on) t_aborted = true;
      return go_on;
    };
  }
  return o;
}

mmism::Frame to_frame(const mmism_frame& c) {
  mmism::Frame f;
  f.rgb = c.rgb;
  f.width = c.width;
  f.height = c.height;
  f.depth = c.depth;
  f.sparse_grid = c.sparse_grid;
  f.fx = c.fx;
  f.fy = c.fy;
  f.cx = c.cx;
  f.cy = c.cy;
  f.has_pose = c.has_pose != 0;
  std::copy(c.pose, c.pose + 16, f.pose.begin());
  f.timestamp = c.timestamp;
  return f;
}

mmism_status null_argument(const char* function, const char* argument) {
  return fail(MMISM_ERROR_INVALID_ARGUMENT, std::string(function) + ": " + argument + " is NULL");
}

const char* class_name(const std::vector<std::string>& names, int index) {
  return index >= 0 && index < int(names.size()) ? names[size_t(index)].c_str() : nullptr;
}

// MMISM_OK when index is in [0, count), else the error naming the call and the range.
mmism_status check_index(const char* function, int index, size_t count) {
  if (index >= 0 && size_t(index) < count) return MMISM_OK;
  return fail(MMISM_ERROR_INVALID_ARGUMENT, std::string(function) + ": index " + std::to_string(index) +
                                                " out of range [0, " + std::to_string(count) + ")");
}

// For the getter `function`: *item = the index-th entry of the result's `list`, or the status
// naming a NULL result, a NULL required output (out_name given) or an index out of range.
template <class T>
mmism_status result_item(const char* function, const mmism_result* r, const void* out,
                         const char* out_name, const std::vector<T> mmism::Result::*list, int index,
                         const T** item) {
  if (!r) return null_argument(function, "result");
  if (out_name && !out) return null_argument(function, out_name);
  const std::vector<T>& items = r->result.*list;
  if (mmism_status st = check_index(function, index, items.size())) return st;
  *item = &items[size_t(index)];
  return MMISM_OK;
}

mmism_status load(const char* function, const mmism_options* opts, mmism_model** out,
                  const std::function<std::shared_ptr<const mmism::Model>(const mmism::Options&)>& open) {
  if (!out) return null_argument(function, "model");
  *out = nullptr;
  return guarded(MMISM_ERROR_LOAD, [&] {
    auto handle = std::make_unique<mmism_model>();
    handle->model = open(to_options(opts));
    *out = handle.release();
  });
}

}  // namespace

extern "C" {

const char* mmism_version(void) { return mmism::version(); }
const char* mmism_last_error(void) { return t_last_error.c_str(); }

const char* mmism_status_str(mmism_status status) {
  switch (status) {
    case MMISM_OK: return "ok";
    case MMISM_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case MMISM_ERROR_LOAD: return "cannot load the weights file";
    case MMISM_ERROR_RUN: return "run failed";
    case MMISM_ERROR_ABORTED: return "aborted by the progress callback";
    case MMISM_ERROR_OUT_OF_MEMORY: return "out of memory";
    case MMISM_ERROR_INTERNAL: return "internal error";
  }
  return "unknown status";
}

void mmism_options_init(mmism_options* opts) {
  if (opts) *opts = mmism_options{};
}

void mmism_frame_init(mmism_frame* frame) {
  if (!frame) return;
  *frame = mmism_frame{};
  frame->width = 256;
  frame->height = 192;
}

mmism_status mmism_tasks_parse(const char* list, uint32_t* mask) {
  if (!list) return null_argument("mmism_tasks_parse", "list");
  if (!mask) return null_argument("mmism_tasks_parse", "mask");
  return guarded(MMISM_ERROR_INVALID_ARGUMENT, [&] { *mask = mmism::Tasks::parse(list).bits(); });
}

mmism_status mmism_model_load(const char* path, const mmism_options* opts, mmism_model** model) {
  if (!path) return null_argument("mmism_model_load", "path");
  return load("mmism_model_load", opts, model,
              [&](const mmism::Options& o) { return mmism::Model::load(path, o); });
}

mmism_status mmism_model_load_from_memory(const void* data, size_t size, const mmism_options* opts,
                                          mmism_model** model) {
  return load("mmism_model_load_from_memory", opts, model, [&](const mmism::Options& o) {
    return mmism::Model::load_from_memory(data, size, o);
  });
}

void mmism_model_free(mmism_model* model) { delete model; }

uint32_t mmism_model_tasks(const mmism_model* m) { return m ? m->model->available_tasks().bits() : 0; }
int mmism_model_input_width(const mmism_model* m) { return m ? m->model->input_width() : 0; }
int mmism_model_input_height(const mmism_model* m) { return m ? m->model->input_height() : 0; }
int mmism_model_seg_class_count(const mmism_model* m) {
  return m ? int(m->model->seg_class_names().size()) : 0;
}
const char* mmism_model_seg_class_name(const mmism_model* m, int index) {
  return m ? class_name(m->model->seg_class_names(), index) : nullptr;
}
int mmism_model_det_class_count(const mmism_model* m) {
  return m ? int(m->model->det_class_names().size()) : 0;
}
const char* mmism_model_det_class_name(const mmism_model* m, int index) {
  return m ? class_name(m->model->det_class_names(), index) : nullptr;
}

mmism_status mmism_state_new(const mmism_model* model, mmism_state** state) {
  if (!state) return null_argument("mmism_state_new", "state");
  *state = nullptr;
  if (!model) return null_argument("mmism_state_new", "model");
  return guarded(MMISM_ERROR_INTERNAL, [&] {
    auto handle = std::make_unique<mmism_state>();
    handle->owner = model;
    handle->state = model->model->new_state();
    *state = handle.release();
  });
}

void mmism_state_free(mmism_state* state) { delete state; }
void mmism_state_reset(mmism_state* state) {
  if (state) state->state->reset();
}

mmism_status mmism_state_copy_sequence(const mmism_state* from, mmism_state* to) {
  if (!from) return null_argument("mmism_state_copy_sequence", "from");
  if (!to) return null_argument("mmism_state_copy_sequence", "to");
  if (from->owner != to->owner)
    return fail(MMISM_ERROR_INVALID_ARGUMENT, "mmism_state_copy_sequence: the states come from two different models");
  return guarded(MMISM_ERROR_INVALID_ARGUMENT, [&] {
    thread_local std::vector<float> features;  // reused: a handover per frame allocates nothing
    from->state->copy_sequence_to(features);
    to->state->set_sequence(features);
  });
}

mmism_status mmism_result_new(mmism_result** result) {
  if (!result) return null_argument("mmism_result_new", "result");
  *result = nullptr;
  return guarded(MMISM_ERROR_INTERNAL, [&] { *result = new mmism_result(); });
}

void mmism_result_free(mmism_result* result) { delete result; }

mmism_status mmism_run(const mmism_model* model, const mmism_frame* frame, uint32_t tasks,
                       mmism_state* state, mmism_result* result) {
  if (!model) return null_argument("mmism_run", "model");
  if (!frame) return null_argument("mmism_run", "frame");
  if (!state) return null_argument("mmism_run", "state");
  if (!result) return null_argument("mmism_run", "result");
  if (tasks & ~mmism::Tasks::all().bits())
    return fail(MMISM_ERROR_INVALID_ARGUMENT,
                "mmism_run: task mask " + std::to_string(tasks) + " has bits beyond MMISM_TASK_ALL");
  if (state->owner != model)
    return fail(MMISM_ERROR_INVALID_ARGUMENT, "mmism_run: the state was made by another model");
  t_aborted = false;
  const mmism_status status = guarded(MMISM_ERROR_RUN, [&] {
    model->model->run(to_frame(*frame), mmism::Tasks::from_bits(tasks), *state->state,
                      result->result);
  });
  return status == MMISM_ERROR_RUN && t_aborted ? MMISM_ERROR_ABORTED : status;
}

int mmism_result_width(const mmism_result* r) { return r ? r->result.width : 0; }
int mmism_result_height(const mmism_result* r) { return r ? r->result.height : 0; }
const float* mmism_result_depth(const mmism_result* r) {
  return r && !r->result.depth.empty() ? r->result.depth.data() : nullptr;
}
const uint8_t* mmism_result_labels(const mmism_result* r) {
  return r && !r->result.labels.empty() ? r->result.labels.data() : nullptr;
}

int mmism_result_person_count(const mmism_result* r) { return r ? int(r->result.people.size()) : 0; }
mmism_status mmism_result_person(const mmism_result* r, int index, mmism_person* out) {
  const mmism::Person* p = nullptr;
  if (mmism_status st = result_item("mmism_result_person", r, out, "person", &mmism::Result::people, index, &p))
    return st;
  *out = mmism_person{p->x1, p->y1, p->x2, p->y2, p->score, {}};
  for (int j = 0; j < 17; ++j) {
    out->keypoints[j][0] = p->keypoints[j].x;
    out->keypoints[j][1] = p->keypoints[j].y;
    out->keypoints[j][2] = p->keypoints[j].score;
  }
  return MMISM_OK;
}

int mmism_result_box_count(const mmism_result* r) { return r ? int(r->result.boxes.size()) : 0; }
mmism_status mmism_result_box(const mmism_result* r, int index, mmism_box3d* out) {
  const mmism::Box3D* b = nullptr;
  if (mmism_status st = result_item("mmism_result_box", r, out, "box", &mmism::Result::boxes, index, &b))
    return st;
  out->label = b->label;
  out->score = b->score;
  std::copy(b->center.begin(), b->center.end(), out->center);
  std::copy(b->size.begin(), b->size.end(), out->size);
  out->heading = b->heading;
  std::copy(b->centroid.begin(), b->centroid.end(), out->centroid);
  std::copy(b->axes.begin(), b->axes.end(), out->axes);
  std::copy(b->lengths.begin(), b->lengths.end(), out->lengths);
  return MMISM_OK;
}

int mmism_result_ego(const mmism_result* r, double ego[6]) {
  if (!r || !r->result.has_ego) return 0;
  if (ego) std::copy(r->result.ego.begin(), r->result.ego.end(), ego);
  return 1;
}

int mmism_result_timing_count(const mmism_result* r) { return r ? int(r->result.timings.size()) : 0; }
mmism_status mmism_result_timing(const mmism_result* r, int index, const char** name, double* ms,
                                 double* gflop) {
  const mmism::StageTime* t = nullptr;
  if (mmism_status st = result_item("mmism_result_timing", r, nullptr, nullptr, &mmism::Result::timings, index, &t))
    return st;
  if (name) *name = t->name.c_str();
  if (ms) *ms = t->ms;
  if (gflop) *gflop = t->gflop;
  return MMISM_OK;
}

}  // extern "C"
