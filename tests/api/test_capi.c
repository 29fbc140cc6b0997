/* The C API (include/mmism/mmism_c.h), compiled as C: load with log and progress callbacks
 * carrying user_data, run every task into a reused result, read it through the accessors, and
 * get a status plus a message naming the problem for bad files, frames and arguments. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mmism/mmism_c.h>

static int failures = 0;
#define CHECK(cond)                                                        \
  do {                                                                     \
    if (!(cond)) {                                                         \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                          \
    }                                                                      \
  } while (0)
/* The call failed with `status` and mmism_last_error() mentions `part`. */
#define CHECK_FAILS(call, status, part)                                    \
  do {                                                                     \
    CHECK((call) == (status));                                             \
    if (!strstr(mmism_last_error(), (part))) {                             \
      fprintf(stderr, "%s:%d: last error \"%s\" lacks \"%s\"\n", __FILE__, __LINE__, \
              mmism_last_error(), (part));                                 \
      ++failures;                                                          \
    }                                                                      \
  } while (0)

typedef struct { int messages; int info; } LogSeen;
static void on_log(void* user_data, mmism_log_level level, const char* message) {
  LogSeen* seen = (LogSeen*)user_data;
  seen->messages++;
  if (level == MMISM_LOG_INFO && strstr(message, "loaded")) seen->info++;
}

typedef struct { int calls; double last_fraction; int stop_after; } Progress;
static int on_progress(void* user_data, const char* part, double fraction) {
  Progress* p = (Progress*)user_data;
  p->calls++;
  p->last_fraction = fraction;
  (void)part;
  return p->stop_after == 0 || p->calls < p->stop_after;
}

enum { W = 256, H = 192 };
static uint8_t rgb[W * H * 3];
static uint8_t rgb_next[W * H * 3]; /* the next frame: rgb one row down */
static float depth[W * H];

static void make_frame(mmism_frame* f) {
  int u, v;
  for (v = 0; v < H; ++v)
    for (u = 0; u < W; ++u) {
      int i = v * W + u;
      rgb[3 * i + 0] = (uint8_t)((u * 3) % 256);
      rgb[3 * i + 1] = (uint8_t)((v * 5 + u / 7) % 256);
      rgb[3 * i + 2] = (uint8_t)(128 + 100 * sin((u + v) / 19.0));
      depth[i] = (i % 11 == 0) ? 0.f : 1.f + 4.f * (1.f - (float)v / H);
    }
  mmism_frame_init(f);
  f->rgb = rgb;
  f->depth = depth;
  f->fx = f->fy = 211.5f;
  f->cx = 127.5f;
  f->cy = 95.5f;
  f->has_pose = 1;
  f->pose[0] = 1; f->pose[6] = 1; f->pose[9] = -1; f->pose[11] = 1.4; f->pose[15] = 1;
}

int main(int argc, char** argv) {
  mmism_options opts;
  mmism_model* model = NULL;
  mmism_state* state = NULL;
  mmism_result* result = NULL;
  mmism_frame frame;
  LogSeen seen = {0, 0};
  Progress progress = {0, 0.0, 0};
  uint32_t mask = 0;
  int i;
  if (argc < 2) {
    fprintf(stderr, "usage: test_capi WEIGHTS\n");
    return 2;
  }
  CHECK(strlen(mmism_version()) >= 5);
  CHECK(strcmp(mmism_version(), MMISM_VERSION_STRING) == 0);

  /* Task names and masks. */
  CHECK(mmism_tasks_parse("seg, depth", &mask) == MMISM_OK);
  CHECK(mask == (MMISM_TASK_DEPTH | MMISM_TASK_SEG));
  CHECK(mmism_tasks_parse("all", &mask) == MMISM_OK && mask == MMISM_TASK_ALL);
  CHECK_FAILS(mmism_tasks_parse("depth,sef", &mask), MMISM_ERROR_INVALID_ARGUMENT, "sef");
  CHECK_FAILS(mmism_tasks_parse(NULL, &mask), MMISM_ERROR_INVALID_ARGUMENT, "list");

  /* Bad files name the file; the out-pointer is cleared. */
  model = (mmism_model*)&seen;
  CHECK_FAILS(mmism_model_load("/nonexistent/x.safetensors", NULL, &model), MMISM_ERROR_LOAD,
              "/nonexistent/x.safetensors");
  CHECK(model == NULL);
  CHECK_FAILS(mmism_model_load_from_memory("junk", 4, NULL, &model), MMISM_ERROR_LOAD, "<memory>");
  CHECK_FAILS(mmism_model_load(argv[1], NULL, NULL), MMISM_ERROR_INVALID_ARGUMENT, "model");

  mmism_options_init(&opts);
  opts.threads = 1;
  opts.log = on_log;
  opts.log_user_data = &seen;
  opts.progress = on_progress;
  opts.progress_user_data = &progress;
  if (mmism_model_load(argv[1], &opts, &model) != MMISM_OK) {
    fprintf(stderr, "load: %s\n", mmism_last_error());
    return 1;
  }
  CHECK(strcmp(mmism_last_error(), "") != 0); /* the last failure stays until the next one */
  CHECK(seen.info == 1);
  CHECK(mmism_model_tasks(model) == MMISM_TASK_ALL);
  CHECK(mmism_model_input_width(model) == 256 && mmism_model_input_height(model) == 192);
  CHECK(mmism_model_seg_class_count(model) == 150);
  CHECK(mmism_model_det_class_count(model) == 17);
  CHECK(mmism_model_det_class_name(model, 0) != NULL && mmism_model_det_class_name(model, 17) == NULL);
  CHECK(mmism_model_seg_class_name(model, -1) == NULL);

  CHECK(mmism_state_new(model, &state) == MMISM_OK);
  CHECK(mmism_result_new(&result) == MMISM_OK);
  make_frame(&frame);

  /* Two frames of every task into the same result: the second has ego-motion. */
  CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, state, result) == MMISM_OK);
  CHECK(progress.calls == 3 && progress.last_fraction == 1.0); /* network2d.front, network2d, detector3d */
  CHECK(mmism_result_ego(result, NULL) == 0);
  CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, state, result) == MMISM_OK);
  {
    const float* d = mmism_result_depth(result);
    const uint8_t* labels = mmism_result_labels(result);
    double ego[6];
    const char* name = NULL;
    double ms = -1, gflop = -1;
    mmism_person person;
    mmism_box3d box;
    CHECK(mmism_result_width(result) == W && mmism_result_height(result) == H);
    CHECK(d != NULL && labels != NULL);
    for (i = 0; d && i < W * H; ++i)
      if (!(d[i] >= 0.1f - 1e-5f && d[i] <= 10.f + 1e-4f)) { CHECK(!"depth outside [0.1, 10] m"); break; }
    for (i = 0; labels && i < W * H; ++i)
      if (labels[i] >= 150) { CHECK(!"label beyond 150 classes"); break; }
    CHECK(mmism_result_ego(result, ego) == 1);
    for (i = 0; i < 6; ++i) CHECK(isfinite(ego[i]));
    for (i = 0; i < mmism_result_person_count(result); ++i) {
      CHECK(mmism_result_person(result, i, &person) == MMISM_OK);
      CHECK(person.x2 >= person.x1 && person.keypoints[16][2] >= 0.f);
    }
    for (i = 0; i < mmism_result_box_count(result); ++i) {
      CHECK(mmism_result_box(result, i, &box) == MMISM_OK);
      CHECK(box.label >= 0 && box.label < 17 && box.size[0] >= 0.f);
    }
    CHECK_FAILS(mmism_result_person(result, mmism_result_person_count(result), &person),
                MMISM_ERROR_INVALID_ARGUMENT, "out of range");
    CHECK_FAILS(mmism_result_box(result, -1, &box), MMISM_ERROR_INVALID_ARGUMENT, "out of range");
    CHECK(mmism_result_timing_count(result) > 1);
    CHECK(mmism_result_timing(result, mmism_result_timing_count(result) - 1, &name, &ms, &gflop) == MMISM_OK);
    CHECK(name && strcmp(name, "total") == 0 && ms >= 0 && gflop > 0);
  }

  /* Fewer tasks: the others read as not computed. */
  CHECK(mmism_run(model, &frame, MMISM_TASK_SEG, state, result) == MMISM_OK);
  CHECK(mmism_result_depth(result) == NULL && mmism_result_labels(result) != NULL);
  CHECK(mmism_result_box_count(result) == 0);

  /* Bad frames and arguments: a status and a message, never a crash. */
  frame.width = 320;
  CHECK_FAILS(mmism_run(model, &frame, MMISM_TASK_DEPTH, state, result), MMISM_ERROR_RUN, "resize");
  frame.width = W;
  frame.sparse_grid = depth;
  CHECK_FAILS(mmism_run(model, &frame, MMISM_TASK_DEPTH, state, result), MMISM_ERROR_RUN, "exactly one");
  frame.sparse_grid = NULL;
  CHECK_FAILS(mmism_run(model, &frame, 0, state, result), MMISM_ERROR_RUN, "no task");
  CHECK_FAILS(mmism_run(model, &frame, 64, state, result), MMISM_ERROR_INVALID_ARGUMENT, "64");
  CHECK_FAILS(mmism_run(model, NULL, MMISM_TASK_DEPTH, state, result), MMISM_ERROR_INVALID_ARGUMENT, "frame");
  CHECK_FAILS(mmism_run(model, &frame, MMISM_TASK_DEPTH, state, NULL), MMISM_ERROR_INVALID_ARGUMENT, "result");
  {
    mmism_model* other = NULL;
    CHECK(mmism_model_load(argv[1], NULL, &other) == MMISM_OK);
    CHECK_FAILS(mmism_run(other, &frame, MMISM_TASK_DEPTH, state, result), MMISM_ERROR_INVALID_ARGUMENT,
                "another model");
    mmism_model_free(other);
  }

  /* The progress callback stops a run: its own status, then the next run works again. */
  progress.calls = 0;
  progress.stop_after = 1;
  CHECK_FAILS(mmism_run(model, &frame, MMISM_TASK_ALL, state, result), MMISM_ERROR_ABORTED, "aborted");
  CHECK(progress.calls == 1);
  progress.stop_after = 0;
  CHECK(mmism_run(model, &frame, MMISM_TASK_DEPTH, state, result) == MMISM_OK);
  CHECK(strcmp(mmism_status_str(MMISM_ERROR_ABORTED), "aborted by the progress callback") == 0);

  /* The sequence moves to another state: frame 1 on `state`, handed over, then frame 2 on the
   * second state has the ego-motion that frame 2 on `state` itself has, bit for bit. */
  {
    mmism_state* second = NULL;
    mmism_state* foreign = NULL;
    mmism_model* other = NULL;
    double ego_own[6], ego_moved[6];
    CHECK(mmism_state_new(model, &second) == MMISM_OK);
    mmism_state_reset(state);
    CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, state, result) == MMISM_OK);
    CHECK(mmism_state_copy_sequence(state, second) == MMISM_OK);
    memcpy(rgb_next, rgb + 3 * W, sizeof rgb_next - 3 * W);
    memcpy(rgb_next + sizeof rgb_next - 3 * W, rgb + sizeof rgb - 3 * W, 3 * W);
    frame.rgb = rgb_next;
    CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, state, result) == MMISM_OK);
    CHECK(mmism_result_ego(result, ego_own) == 1);
    CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, second, result) == MMISM_OK);
    CHECK(mmism_result_ego(result, ego_moved) == 1);
    CHECK(memcmp(ego_own, ego_moved, sizeof ego_own) == 0);
    frame.rgb = rgb;
    /* Nothing to carry (a reset state): the target starts a new sequence. */
    mmism_state_reset(state);
    CHECK(mmism_state_copy_sequence(state, second) == MMISM_OK);
    CHECK(mmism_run(model, &frame, MMISM_TASK_ALL, second, result) == MMISM_OK);
    CHECK(mmism_result_ego(result, NULL) == 0);
    CHECK_FAILS(mmism_state_copy_sequence(NULL, second), MMISM_ERROR_INVALID_ARGUMENT, "from is NULL");
    CHECK_FAILS(mmism_state_copy_sequence(state, NULL), MMISM_ERROR_INVALID_ARGUMENT, "to is NULL");
    CHECK(mmism_model_load(argv[1], NULL, &other) == MMISM_OK);
    CHECK(mmism_state_new(other, &foreign) == MMISM_OK);
    CHECK_FAILS(mmism_state_copy_sequence(second, foreign), MMISM_ERROR_INVALID_ARGUMENT, "two different models");
    mmism_state_free(foreign);
    mmism_model_free(other);
    mmism_state_free(second);
  }

  mmism_state_reset(state);
  mmism_result_free(result);
  mmism_state_free(state);
  mmism_model_free(model);
  mmism_model_free(NULL);
  if (failures) fprintf(stderr, "%d check(s) failed\n", failures);
  else printf("all C API checks passed\n");
  return failures ? 1 : 0;
}
