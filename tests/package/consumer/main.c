/* A C app on the installed mmism: the C API of mmism/mmism_c.h on a mid-grey frame. */
#include <mmism/mmism_c.h>
#include <stdio.h>
#include <string.h>

static uint8_t rgb[256 * 192 * 3];
static float sparse[48 * 64];

int main(int argc, char** argv) {
  mmism_model* model = NULL;
  mmism_state* state = NULL;
  mmism_result* result = NULL;
  mmism_frame frame;
  mmism_status st;
  if (argc < 2) return 2;
  if (mmism_model_load(argv[1], NULL, &model) != MMISM_OK) {
    fprintf(stderr, "%s\n", mmism_last_error());
    return 1;
  }
  memset(rgb, 128, sizeof rgb);
  mmism_frame_init(&frame);
  frame.rgb = rgb;
  frame.sparse_grid = sparse;
  frame.fx = frame.fy = 211.5f;
  frame.cx = 127.5f;
  frame.cy = 95.5f;
  mmism_state_new(model, &state);
  mmism_result_new(&result);
  st = mmism_run(model, &frame, MMISM_TASK_DEPTH | MMISM_TASK_SEG, state, result);
  if (st != MMISM_OK) fprintf(stderr, "%s: %s\n", mmism_status_str(st), mmism_last_error());
  else printf("c: depth %s, labels %s\n", mmism_result_depth(result) ? "yes" : "no",
              mmism_result_labels(result) ? "yes" : "no");
  mmism_result_free(result);
  mmism_state_free(state);
  mmism_model_free(model);
  return st == MMISM_OK ? 0 : 1;
}
