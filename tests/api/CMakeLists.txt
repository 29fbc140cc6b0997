# The installable API beyond mmism.h: the C API (compiled as C; include/mmism/mmism_c.h must stay
# valid C99) and the ARKitScenes frame reader mmism/frame_io.h (target mmism::io).
enable_language(C)
add_executable(api_capi test_capi.c)
set_target_properties(api_capi PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(api_capi PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(api_capi PRIVATE mmism m)
add_test(NAME api_capi COMMAND api_capi ${MMISM_GOLDEN_DIR}/model_weights/random.safetensors)
set_tests_properties(api_capi PROPERTIES FIXTURES_REQUIRED model_weights)

if(TARGET mmism::io)
  mmism_add_gtest(NAME api_frame_io SOURCES test_frame_io.cpp LIBS mmism::io ${OpenCV_LIBS})
  target_include_directories(api_frame_io PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
