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
  ${CMAKE_SOURCE_DIR}/src/weights/model_limits.cpp
  ${CMAKE_SOURCE_DIR}/src/runtime/tensor.cpp)
add_library(mmism_fuzz_weights STATIC ${MMISM_FUZZ_LIB_SOURCES})
target_include_directories(mmism_fuzz_weights PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR})
target_link_libraries(mmism_fuzz_weights PUBLIC nlohmann_json::nlohmann_json)

function(mmism_add_fuzzer name lib)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${lib})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()
mmism_add_fuzzer(fuzz_weights mmism_fuzz_weights)
mmism_add_fuzzer(fuzz_config mmism_fuzz_weights)

# Scene readers: .traj, .pincam, annotation / box JSON, and image decoding with the header
# limits (PNG bytes in). Only the parsing sources, with OpenCV for the image decoder.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(mmism_fuzz_io STATIC
  ${CMAKE_SOURCE_DIR}/src/io/scene_traj.cpp
  ${CMAKE_SOURCE_DIR}/src/io/scene_frame.cpp
  ${CMAKE_SOURCE_DIR}/src/io/scene_find.cpp
  ${CMAKE_SOURCE_DIR}/src/io/scene_annotation.cpp
  ${CMAKE_SOURCE_DIR}/src/io/file_probe.cpp
  ${CMAKE_SOURCE_DIR}/src/io/image_read.cpp)
target_include_directories(mmism_fuzz_io PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}
  ${CMAKE_SOURCE_DIR}/include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(mmism_fuzz_io PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen ${OpenCV_LIBS})

foreach(t fuzz_traj fuzz_pincam fuzz_annotation fuzz_frame)
  mmism_add_fuzzer(${t} mmism_fuzz_io)
endforeach()
