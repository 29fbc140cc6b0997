cmake_minimum_required(VERSION 3.18)
project(mmism VERSION 0.1.0 LANGUAGES CXX)

# Options -------------------------------------------------------------------
# Portable by default: what `cmake --install` packages get runs on any CPU of the architecture,
# and on x86-64 its kernels still use AVX-512 or AVX2 through runtime dispatch (1-4 % slower
# than -march=native here, docs/performance.md). tools/build turns it OFF for development.
option(MMISM_PORTABLE "Build without -march=native (packages, cross-compiling): x86-64 kernels dispatch by cpuid" ON)
option(MMISM_BUILD_IO "Build the OpenCV/PCL I/O library and the mmism CLI" ON)
option(MMISM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MMISM_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(MMISM_FUZZ "Build the libFuzzer target for the weights reader (needs clang)" OFF)
option(MMISM_SHARED "Build and install libmmism as a shared library exporting only the public API" OFF)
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
# A portable x86-64 build compiles the kernels for AVX-512, AVX2 + FMA and SSE2 and picks one at
# load by cpuid (src/kernels/isa.h); everything else is plain x86-64. Not in instrumented
# builds (fuzzing, sanitizers): the partial link is untested with their runtime hooks, and the
# baseline alone is what they test.
set(MMISM_ISA_DISPATCH OFF)
if(MMISM_PORTABLE AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT MMISM_FUZZ
   AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  set(MMISM_ISA_DISPATCH ON)
  include(tools/cmake/isa_dispatch.cmake)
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

# Inference core: Eigen, nlohmann-json and OpenMP only ---------------------------
# Every folder is one static library with its own CMakeLists.txt, linking only the folders below
# it (tests/layout checks that every #include points down this graph):
#   src/runtime <- src/kernels, src/weights, src/geometry; src/kernels + src/weights <- src/layers
#   <- backbones, neck <- heads (+ src/geometry) <- src/model (mmism) <- src/io <- src/eval <- tools/cli
# One include root for all of them: the repository root ("src/kernels/gemm.h", "heads/...");
# the public headers as <mmism/...>.
set(MMISM_CORE_DEFS EIGEN_DONT_PARALLELIZE EIGEN_NO_DEBUG)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})  # the libraries side by side (tools/cross-arm64)

# mmism_folder_library(name [DEPS lib...]): the library of the calling folder's own .cpp files;
# DEPS are the folder libraries it may use.
function(mmism_folder_library name)
  cmake_parse_arguments(L "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_compile_definitions(${name} PRIVATE ${MMISM_CORE_DEFS})
  # Header-only Eigen and nlohmann-json stay out of the installed link interface (a consumer
  # needs neither).
  target_link_libraries(${name} PUBLIC ${L_DEPS} OpenMP::OpenMP_CXX
    PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen> $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
endfunction()

set(MMISM_CORE_FOLDERS src/runtime src/kernels src/weights src/layers src/geometry backbones neck heads
    src/model)
set(MMISM_CORE_TARGETS mmism_runtime mmism_kernels mmism_weights mmism_layers mmism_geometry
    mmism_backbones mmism_neck mmism_heads mmism)
foreach(dir ${MMISM_CORE_FOLDERS})
  add_subdirectory(${dir})
endforeach()
add_library(mmism::mmism ALIAS mmism)
set(MMISM_CORE_PARTS ${MMISM_CORE_TARGETS})  # the folder libraries under the public mmism one
list(REMOVE_ITEM MMISM_CORE_PARTS mmism)

# Internal interface for tests and benchmarks: the core's private headers and their libraries.
add_library(mmism_internal INTERFACE)
target_include_directories(mmism_internal INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(mmism_internal INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
target_compile_definitions(mmism_internal INTERFACE ${MMISM_CORE_DEFS})

# I/O, drawing, metrics and CLI: OpenCV and PCL live only here ---------------------
if(MMISM_BUILD_IO)
  # Found here, not in src/io, because mmism::io (tools/cmake/mmism_api.cmake) links it too.
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  add_subdirectory(src/io)
  add_subdirectory(src/eval)
  add_subdirectory(tools/cli)
endif()

# The public API an app ships: C API, MMISM_SHARED, mmism::io, install and package config.
include(GNUInstallDirs)
include(tools/cmake/mmism_api.cmake)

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
