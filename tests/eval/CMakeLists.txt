# Metrics (src/eval) and the `mmism eval` / `mmism synth` commands (tools/cli/cmd_eval.cpp,
# cmd_synth.cpp, compiled in here since the CLI is an executable).
mmism_add_gtest(NAME eval_metrics_test SOURCES metrics_test.cpp LIBS mmism_eval)
mmism_add_gtest(NAME eval_driver_test SOURCES driver_test.cpp
  ${CMAKE_SOURCE_DIR}/tools/cli/cmd_eval.cpp ${CMAKE_SOURCE_DIR}/tools/cli/cmd_synth.cpp
  LIBS mmism_eval)
mmism_add_gtest(NAME eval_pose_ego_test SOURCES pose_ego_test.cpp LIBS mmism_eval)
