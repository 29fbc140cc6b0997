# Weights reader, config and `mmism info` summary (src/weights).
mmism_add_golden(NAME weights_files SCRIPT tests/weights/make_weights_files.py)

mmism_add_gtest(NAME test_weights
  SOURCES test_weights_reader.cpp test_weights_roundtrip.cpp test_config.cpp test_describe.cpp test_model_limits.cpp
          weights_builder.cpp
  LIBS mmism_weights
  FIXTURES weights_files)
# `mmism info` is tested here on its own (its source compiled in), without OpenCV/PCL.
mmism_add_gtest(NAME test_cmd_info
  SOURCES test_cmd_info.cpp weights_builder.cpp ${CMAKE_SOURCE_DIR}/tools/cli/cmd_info.cpp
  LIBS mmism_weights mmism_kernels)
# test_weights writes the hostile and bit-flipped cases the Python reader is checked against.
set_tests_properties(test_weights PROPERTIES FIXTURES_SETUP weights_cases)

add_test(NAME weights_python_reader
  COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_python_reader.py ${CMAKE_BINARY_DIR}/weights_cases)
set_tests_properties(weights_python_reader PROPERTIES FIXTURES_REQUIRED weights_cases
  ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/weights_format")

# Every tensor of a weights file is read by some layer and every bias a layer has is there.
mmism_add_golden(NAME unused_tensors SCRIPT tests/weights/make_unused_files.py)
mmism_add_gtest(NAME weights_used_tensors SOURCES test_unused_tensors.cpp weights_builder.cpp LIBS mmism
  FIXTURES unused_tensors)
