# End-to-end CLI tests: synthetic scenes (`mmism synth`), every `run` output, --resume,
# a corrupted frame, shards, eval, dump, verify, usage errors; and parity with the PyTorch
# reference; the reliability cases of issue 12 (cli_reliability.py); the frame pipeline against
# --serial (cli_pipeline.py); bench --contend starting and stopping its competitor (cli_bench_contend.py). Weights: the model_weights fixture of tests/model (tools/export.py --random --seed 0).
if(TARGET mmism_cli)
  mmism_add_gtest(NAME cli_writers SOURCES test_writers.cpp LIBS mmism_io)
  mmism_add_gtest(NAME cli_io_window SOURCES test_io_window.cpp)
  set(W ${MMISM_GOLDEN_DIR}/model_weights)
  add_test(NAME cli_end_to_end
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_end_to_end.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --depth-only ${W}/depth_only.safetensors
      --work ${CMAKE_BINARY_DIR}/test_work/cli_end_to_end)
  add_test(NAME cli_parity
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_parity.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --work ${CMAKE_BINARY_DIR}/test_work/cli_parity)
  add_test(NAME cli_usage
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_usage.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --depth-only ${W}/depth_only.safetensors
      --work ${CMAKE_BINARY_DIR}/test_work/cli_usage)
  set_tests_properties(cli_usage PROPERTIES FIXTURES_REQUIRED model_weights)
  add_test(NAME cli_reliability
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_reliability.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --work ${CMAKE_BINARY_DIR}/test_work/cli_reliability)
  add_test(NAME cli_pipeline
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_pipeline.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --work ${CMAKE_BINARY_DIR}/test_work/cli_pipeline)
  add_test(NAME cli_bench_contend
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli_bench_contend.py --mmism $<TARGET_FILE:mmism_cli>
      --weights ${W}/random.safetensors --work ${CMAKE_BINARY_DIR}/test_work/cli_bench_contend)
  set_tests_properties(cli_end_to_end cli_parity cli_reliability cli_pipeline cli_bench_contend PROPERTIES FIXTURES_REQUIRED model_weights
    ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools:${CMAKE_SOURCE_DIR}/weights_format")
endif()
