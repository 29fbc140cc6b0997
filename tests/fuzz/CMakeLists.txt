# libFuzzer targets for the weights reader and the config parser. Built only with
# -DMMISM_FUZZ=ON and clang (the top CMakeLists adds the sanitizer flags); tools/fuzz builds and
# runs them in build-fuzz. They compile the reader's sources themselves, so nothing but
# src/weights and src/runtime/tensor.cpp is built (no kernels, no OpenCV/PCL).
if(NOT MMISM_FUZZ)
  return()
endif()

set(MMISM_FUZZ_LIB_SOURCES
  ${CMAKE_SOURCE_DIR}/src/weights/weights_file.cpp
  ${CMAKE_SOURCE_DIR}/src/weights/json_strict.cpp
  ${CMAKE_SOURCE_DIR}/src/weights/float_convert.cpp
  ${CMAKE_SOURCE_DIR}/src/weights/config.cpp
  ${CMAKE_SOURCE_DIR}/src/weights/describe.cpp
  ${CMAKE_SOURCE_DIR}/src/runtime/tensor.cpp)
add_library(mmism_fuzz_weights STATIC ${MMISM_FUZZ_LIB_SOURCES})
target_include_directories(mmism_fuzz_weights PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR})
target_link_libraries(mmism_fuzz_weights PUBLIC nlohmann_json::nlohmann_json)

foreach(t fuzz_weights fuzz_config)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE mmism_fuzz_weights)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endforeach()
