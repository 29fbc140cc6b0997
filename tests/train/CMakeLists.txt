# Python tests of the trainer (tools/mmism_train, tools/train), run by Debian's /usr/bin/python3.
# MMISM_CLI: the built `mmism` (synthetic scenes, verify, run, eval); MMISM_POINT_OPS_PATH: where
# the pybind11 module mmism.point_ops is built (the trainer falls back to mmism_ref.point_ops).
set(MMISM_TRAIN_TESTS losses depth_loss precision data point_ops_hook runs ddp export_verify)
foreach(t ${MMISM_TRAIN_TESTS})
  add_test(NAME train_${t}
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  # CPU time is small (tiny inputs, few steps); the timeout leaves room for a loaded machine
  set_tests_properties(train_${t} PROPERTIES TIMEOUT 1200
    ENVIRONMENT "MMISM_CLI=$<TARGET_FILE:mmism_cli>;MMISM_POINT_OPS_PATH=${CMAKE_BINARY_DIR}/python")
endforeach()
