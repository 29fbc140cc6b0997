/* mmism C API: the C++ API of mmism/mmism.h behind opaque handles, for apps in C, Swift or
 * Kotlin (JNI). Every call that can fail returns an mmism_status; on failure,
 * mmism_last_error() gives this thread's message (naming the file or the problem).
 *
 *   mmism_model* model; mmism_state* state; mmism_result* result;
 *   if (mmism_model_load("mmism.safetensors", NULL, &model) != MMISM_OK)
 *     fprintf(stderr, "%s\n", mmism_last_error());
 *   mmism_state_new(model, &state);
 *   mmism_result_new(&result);
 *   mmism_frame f; mmism_frame_init(&f); f.rgb = rgb; f.depth = lidar; f.fx = ...;
 *   mmism_run(model, &f, MMISM_TASK_DEPTH | MMISM_TASK_DET, state, result);
 *   const float* depth = mmism_result_depth(result);   (metres, height x width)
 *   ... mmism_result_free(result); mmism_state_free(state); mmism_model_free(model);
 *
 * Threads: a model is immutable and may be shared; a state and a result belong to one thread
 * at a time. Pointers returned by mmism_result_* stay valid until the next mmism_run into the
 * same result or mmism_result_free. */
#ifndef MMISM_MMISM_C_H
#define MMISM_MMISM_C_H

#include <stddef.h>
#include <stdint.h>

#include <mmism/version.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum mmism_status {
  MMISM_OK = 0,
  MMISM_ERROR_INVALID_ARGUMENT = 1, /* a null handle or pointer, an unknown task name, ... */
  MMISM_ERROR_LOAD = 2,             /* the weights file is missing, unreadable or invalid */
  MMISM_ERROR_RUN = 3,              /* a bad frame, or tasks the weights file lacks */
  MMISM_ERROR_ABORTED = 4,          /* the progress callback returned 0 */
  MMISM_ERROR_OUT_OF_MEMORY = 5,
  MMISM_ERROR_INTERNAL = 6          /* anything else (a bug: please report it) */
} mmism_status;

/* Task masks, combined with |; the bits of mmism::Task. */
#define MMISM_TASK_DEPTH 1u
#define MMISM_TASK_SEG 2u
#define MMISM_TASK_POSE 4u
#define MMISM_TASK_DET 8u
#define MMISM_TASK_EGO 16u
#define MMISM_TASK_ALL 31u

typedef enum mmism_log_level {
  MMISM_LOG_DEBUG = 0,
  MMISM_LOG_INFO = 1,
  MMISM_LOG_WARN = 2,
  MMISM_LOG_ERROR = 3
} mmism_log_level;

/* Callbacks get back the user_data given with them. The progress callback is called by
 * mmism_run between its parts ("network2d.front", "network2d", "detector3d"; first "network2d.lanes"
 * in a two-thread frame with det and another 2D task: mmism.h's ProgressCallback) with the fraction done (0..1], on the
 * thread calling mmism_run; returning 0 aborts the run (MMISM_ERROR_ABORTED). */
typedef void (*mmism_log_fn)(void* user_data, mmism_log_level level, const char* message);
typedef int (*mmism_progress_fn)(void* user_data, const char* part, double fraction);

typedef struct mmism_options {
  int threads; /* 0 = all hardware threads */
  mmism_log_fn log;
  void* log_user_data;
  mmism_progress_fn progress;
  void* progress_user_data;
  int fixed_threads; /* 0 (default): a frame runs on one thread while that is measured to be
                      * faster (another process holding a core); 1: always `threads` */
} mmism_options;

/* One input frame, as mmism::Frame: interleaved 8-bit RGB of width x height (the model input,
 * 256x192), and exactly one of depth (width x height, metres) and sparse_grid (48x64, metres). */
typedef struct mmism_frame {
  const uint8_t* rgb;
  int width, height;
  const float* depth;
  const float* sparse_grid;
  float fx, fy, cx, cy;
  int has_pose;
  double pose[16]; /* camera->world, row-major 4x4 */
  double timestamp;
} mmism_frame;

typedef struct mmism_person {
  float x1, y1, x2, y2, score;  /* box in input pixels */
  float keypoints[17][3];       /* x, y, score (COCO order) */
} mmism_person;

typedef struct mmism_box3d {
  int label;   /* index into mmism_model_det_class_name */
  float score;
  float center[3], size[3], heading; /* upright frame */
  double centroid[3], axes[9], lengths[3]; /* world frame, ARKitScenes annotation form */
} mmism_box3d;

typedef struct mmism_model mmism_model;
typedef struct mmism_state mmism_state;
typedef struct mmism_result mmism_result;

MMISM_API const char* mmism_version(void);          /* the library's "MAJOR.MINOR.PATCH" */
MMISM_API const char* mmism_last_error(void);       /* this thread's last failure; "" if none */
MMISM_API const char* mmism_status_str(mmism_status status);

MMISM_API void mmism_options_init(mmism_options* opts); /* all defaults, no callbacks */
MMISM_API void mmism_frame_init(mmism_frame* frame);    /* 256x192, no data, no pose */
/* "depth,seg,pose,det,ego" or "all" -> a task mask. */
MMISM_API mmism_status mmism_tasks_parse(const char* list, uint32_t* mask);

/* opts may be NULL (defaults). */
MMISM_API mmism_status mmism_model_load(const char* path, const mmism_options* opts,
                                        mmism_model** model);
MMISM_API mmism_status mmism_model_load_from_memory(const void* data, size_t size,
                                                    const mmism_options* opts,
                                                    mmism_model** model);
MMISM_API void mmism_model_free(mmism_model* model); /* NULL is fine */
MMISM_API uint32_t mmism_model_tasks(const mmism_model* model); /* tasks the file holds */
MMISM_API int mmism_model_input_width(const mmism_model* model);
MMISM_API int mmism_model_input_height(const mmism_model* model);
MMISM_API int mmism_model_seg_class_count(const mmism_model* model);
MMISM_API const char* mmism_model_seg_class_name(const mmism_model* model, int index); /* NULL if out of range */
MMISM_API int mmism_model_det_class_count(const mmism_model* model);
MMISM_API const char* mmism_model_det_class_name(const mmism_model* model, int index);

/* A state holds one stream's buffers and the previous frame (ego-motion). */
MMISM_API mmism_status mmism_state_new(const mmism_model* model, mmism_state** state);
MMISM_API void mmism_state_free(mmism_state* state);
MMISM_API void mmism_state_reset(mmism_state* state);
/* Hands what `from` carries to the next frame (the last frame's ego-motion features) to `to`,
 * another state of the same model: then `to` runs the next frame of the video with ego-motion,
 * so two states can run consecutive frames at once (as `mmism run` does). When `from` carries
 * nothing (no frame yet, reset, or weights without ego-motion) `to` is reset. Call it between
 * runs, or from the progress callback of the run on `from` when the part is "network2d" (the
 * features are final then), on that run's thread; `to` must not be running.
 * MMISM_ERROR_INVALID_ARGUMENT: a null state, or states of two different models. */
MMISM_API mmism_status mmism_state_copy_sequence(const mmism_state* from, mmism_state* to);

/* A result is reused by every mmism_run into it: no allocation after the first frame. */
MMISM_API mmism_status mmism_result_new(mmism_result** result);
MMISM_API void mmism_result_free(mmism_result* result);

/* The state must come from this model. */
MMISM_API mmism_status mmism_run(const mmism_model* model, const mmism_frame* frame,
                                 uint32_t tasks, mmism_state* state, mmism_result* result);

MMISM_API int mmism_result_width(const mmism_result* result);
MMISM_API int mmism_result_height(const mmism_result* result);
MMISM_API const float* mmism_result_depth(const mmism_result* result);    /* NULL if not computed */
MMISM_API const uint8_t* mmism_result_labels(const mmism_result* result); /* NULL if not computed */
MMISM_API int mmism_result_person_count(const mmism_result* result);
MMISM_API mmism_status mmism_result_person(const mmism_result* result, int index, mmism_person* person);
MMISM_API int mmism_result_box_count(const mmism_result* result);
MMISM_API mmism_status mmism_result_box(const mmism_result* result, int index, mmism_box3d* box);
/* 1 and the axis-angle (3) + translation (3) of T_{t-1 -> t} when computed, else 0. */
MMISM_API int mmism_result_ego(const mmism_result* result, double ego[6]);
MMISM_API int mmism_result_timing_count(const mmism_result* result);
MMISM_API mmism_status mmism_result_timing(const mmism_result* result, int index,
                                           const char** name, double* ms, double* gflop);

#ifdef __cplusplus
}
#endif

#endif /* MMISM_MMISM_C_H */
