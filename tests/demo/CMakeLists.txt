# The shipped model (models/) and the demo that uses it.
set(MMISM_SHIPPED_MODEL ${CMAKE_SOURCE_DIR}/models/mmism-synthetic-v1.safetensors)
# the shipped weights match their stored self-test vector on this build (docs/interfaces.md, verify)
add_test(NAME shipped_model_verify COMMAND mmism_cli verify ${MMISM_SHIPPED_MODEL})
# tools/demo end to end on the shipped model with this build's CLI (MMISM= skips set-up and build)
add_test(NAME demo_end_to_end
  COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_demo.py)
set_tests_properties(demo_end_to_end PROPERTIES TIMEOUT 900
  ENVIRONMENT "MMISM_CLI=$<TARGET_FILE:mmism_cli>;MMISM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
