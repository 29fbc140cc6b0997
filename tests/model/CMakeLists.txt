# Public API tests (include/mmism/mmism.h): bad input gives mmism::Error, one Model shared by
# threads, the input preparation of docs/model.md §0, Tasks and the version macros; and
# model_run_reuse: run() into a reused Result allocates nothing. Weights from
# tools/export.py --random.
mmism_add_golden(NAME model_weights SCRIPT tests/model/make_weights.py)
mmism_add_gtest(NAME model_api SOURCES test_model_api.cpp LIBS mmism FIXTURES model_weights)
mmism_add_gtest(NAME model_run_reuse SOURCES test_run_reuse.cpp ${CMAKE_SOURCE_DIR}/tests/common/alloc_counter.cpp
  LIBS mmism FIXTURES model_weights)
# The version macros of include/mmism/version.h must be the CMake project's version.
target_compile_definitions(model_api PRIVATE MMISM_PROJECT_VERSION="${PROJECT_VERSION}")
# side_by_side: the two lanes of a two-thread frame (the 2D heads beside the depth head and the
# 3D branch's start).
mmism_add_gtest(NAME model_side_by_side SOURCES test_side_by_side.cpp LIBS mmism)
set_tests_properties(model_side_by_side PROPERTIES TIMEOUT 60)  # a barrier bound to the wrong team hangs
