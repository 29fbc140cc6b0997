cmake_minimum_required(VERSION 3.18)
project(mmism VERSION 0.1.0 LANGUAGES CXX)

# Options -------------------------------------------------------------------
option(MMISM_PORTABLE "Build without -march=native (e.g. for distribution or cross-compiling)" OFF)
option(MMISM_BUILD_IO "Build the OpenCV/PCL I/O library and the mmism CLI" ON)
option(MMISM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MMISM_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(MMISM_FUZZ "Build the libFuzzer target for the weights reader (needs clang)" OFF)
option(MMISM_BUILD_PYTHON "Build the `mmism` Python module (tools/python) when pybind11 is found" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
if(NOT MMISM_PORTABLE)
  add_compile_options(-march=native)
endif()
# The point ops (FPS, ball query, three-NN) must reproduce float32 distances bit for bit
# (docs/model.md §8.5): no fused multiply-add contraction anywhere in the project.
# Eigen's GEMM uses explicit FMA intrinsics, so this costs the conv kernels nothing.
add_compile_options(-ffp-contract=off -Wall -Wextra -Wno-unused-parameter)

# Fuzzing build (tools/fuzz, build dir build-fuzz): every target gets ASan + UBSan (UB aborts) and
# libFuzzer's coverage instrumentation; tests/fuzz links the libFuzzer driver.
if(MMISM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MMISM_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(flann QUIET)

# Inference core: Eigen, FLANN (headers) and nlohmann-json only ---------------
# Split into part libraries so each area builds and tests on its own; `mmism` is the whole core.
set(MMISM_CORE_DEFS EIGEN_DONT_PARALLELIZE EIGEN_NO_DEBUG)
function(mmism_core_part name)
  file(GLOB srcs CONFIGURE_DEPENDS ${ARGN})
  if(NOT srcs)  # an area not written yet
    set(srcs ${CMAKE_CURRENT_BINARY_DIR}/empty_${name}.cpp)
    file(WRITE ${srcs} "")
  endif()
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE ${MMISM_CORE_DEFS})
  target_link_libraries(${name} PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_link_libraries(${name} PUBLIC OpenMP::OpenMP_CXX)
endfunction()

# tensors, threads, npy, kernels
mmism_core_part(mmism_runtime src/runtime/*.cpp src/kernels/*.cpp)
# weights reader and config
mmism_core_part(mmism_weights src/weights/*.cpp)
target_link_libraries(mmism_weights PUBLIC mmism_runtime)
# 2D network: RegNetX, sparse-depth, BiFPN; depth, seg, pose, ego-motion heads
mmism_core_part(mmism_net2d backbones/regnet*.cpp backbones/sparse_depth*.cpp backbones/bifpn*.cpp
  heads/depth*.cpp heads/seg*.cpp heads/pose*.cpp heads/egomotion*.cpp src/model/network2d*.cpp)
target_link_libraries(mmism_net2d PUBLIC mmism_weights mmism_runtime)
# 3D branch: geometry, PointNet++, fusion, VoteNet voting/proposals, box decoding and NMS
mmism_core_part(mmism_net3d src/geometry/*.cpp backbones/pointnet2*.cpp heads/vote*.cpp
  heads/proposal*.cpp heads/box*.cpp heads/fusion*.cpp src/model/detector3d*.cpp)
target_link_libraries(mmism_net3d PUBLIC mmism_weights mmism_runtime)
if(flann_FOUND)
  target_compile_definitions(mmism_net3d PRIVATE MMISM_HAVE_FLANN)
endif()
# the public Model over all parts
mmism_core_part(mmism src/model/model*.cpp src/model/tasks*.cpp)
target_link_libraries(mmism PUBLIC mmism_net2d mmism_net3d mmism_weights mmism_runtime)
add_library(mmism::mmism ALIAS mmism)
set(MMISM_CORE_TARGETS mmism mmism_net2d mmism_net3d mmism_weights mmism_runtime)

# Internal interface for tests, benchmarks and the I/O library: the core's private headers.
add_library(mmism_internal INTERFACE)
target_include_directories(mmism_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mmism_internal INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
target_compile_definitions(mmism_internal INTERFACE ${MMISM_CORE_DEFS})

# I/O, drawing and CLI: OpenCV and PCL live only here ---------------------------
if(MMISM_BUILD_IO)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  # PCL's own CMake config drags in VTK (and MPI on Debian); we need only its PLY I/O,
  # so find the headers and the two libraries directly.
  find_path(PCL_INCLUDE_DIR pcl/io/ply_io.h PATH_SUFFIXES pcl-1.13 pcl-1.12 pcl-1.14)
  find_library(PCL_IO_LIB pcl_io)
  find_library(PCL_COMMON_LIB pcl_common)
  if(PCL_INCLUDE_DIR AND PCL_IO_LIB AND PCL_COMMON_LIB)
    set(PCL_FOUND TRUE)
    set(PCL_INCLUDE_DIRS ${PCL_INCLUDE_DIR} ${EIGEN3_INCLUDE_DIR})
    set(PCL_LIBRARIES ${PCL_IO_LIB} ${PCL_COMMON_LIB})
  endif()
  find_package(CLI11 REQUIRED)
  file(GLOB MMISM_IO_SOURCES CONFIGURE_DEPENDS src/io/*.cpp src/eval/*.cpp)
  if(NOT MMISM_IO_SOURCES)  # the I/O library is still empty early in the project's life
    set(MMISM_IO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/io/io_placeholder.cpp)
    file(WRITE ${MMISM_IO_SOURCES} "")
  endif()
  add_library(mmism_io ${MMISM_IO_SOURCES})
  target_link_libraries(mmism_io PUBLIC mmism mmism_internal PRIVATE ${OpenCV_LIBS})
  target_include_directories(mmism_io PRIVATE ${OpenCV_INCLUDE_DIRS})
  if(PCL_FOUND)
    target_include_directories(mmism_io PRIVATE ${PCL_INCLUDE_DIRS})
    target_link_libraries(mmism_io PRIVATE ${PCL_LIBRARIES})
    target_compile_definitions(mmism_io PRIVATE MMISM_HAVE_PCL)
  endif()

  file(GLOB MMISM_CLI_SOURCES CONFIGURE_DEPENDS tools/cli/*.cpp)
  if(MMISM_CLI_SOURCES)
    add_executable(mmism_cli ${MMISM_CLI_SOURCES})
    set_target_properties(mmism_cli PROPERTIES OUTPUT_NAME mmism RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
    target_link_libraries(mmism_cli PRIVATE mmism_io CLI11::CLI11)
  endif()
endif()

# Python module (tools/python): for Debian's /usr/bin/python3, which has numpy and torch.
if(MMISM_BUILD_PYTHON AND MMISM_BUILD_IO AND NOT MMISM_FUZZ AND NOT CMAKE_CROSSCOMPILING)
  set(PYBIND11_FINDPYTHON ON)
  if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND)
    add_subdirectory(tools/python)
  else()
    message(STATUS "pybind11 not found: the Python module is not built (apt install pybind11-dev)")
  endif()
endif()

if(MMISM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MMISM_BUILD_BENCH)
  add_subdirectory(tools/bench)
endif()
if(MMISM_FUZZ AND NOT MMISM_BUILD_TESTS)  # with the tests on, tests/ picks tests/fuzz up itself
  add_subdirectory(tests/fuzz)
endif()

# Install + CMake package config so other projects can find_package(mmism) -------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS ${MMISM_CORE_TARGETS} EXPORT mmismTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/mmism DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT mmismTargets NAMESPACE mmism:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
configure_package_config_file(tools/cmake/mmismConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/mmismConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/mmismConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/mmismConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/mmismConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
