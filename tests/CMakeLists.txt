# Each area of the suite has its own folder with its own CMakeLists.txt.
find_package(GTest REQUIRED)
include(GoogleTest)
# Python tests and goldens run through tools/python-env: a Python with torch (the user's, else
# Debian's) and OpenBLAS for those processes only, whatever the system BLAS alternative says.
set(MMISM_PYTHON ${CMAKE_SOURCE_DIR}/tools/python-env CACHE FILEPATH "Runs Python with torch for the tests")
if(MMISM_PYTHON STREQUAL "/usr/bin/python3")  # the old default in an existing build folder
  set(MMISM_PYTHON ${CMAKE_SOURCE_DIR}/tools/python-env CACHE FILEPATH "Runs Python with torch for the tests" FORCE)
endif()
set(MMISM_GOLDEN_DIR ${CMAKE_BINARY_DIR}/golden)
# A cross build (tools/cross-arm64) builds the areas that cover every kernel with only the core
# and GoogleTest — kernel goldens, point-op oracles and index identity, the 3D branch against the
# reference — and runs them under CMAKE_CROSSCOMPILING_EMULATOR (qemu); the whole frame is its
# separate verify step. The Python golden steps stay with the host build, whose golden folder it
# reads (MMISM_HOST_GOLDEN_DIR).
set(MMISM_CROSS_TEST_AREAS kernels net3d)
if(CMAKE_CROSSCOMPILING)
  if(NOT MMISM_HOST_GOLDEN_DIR)
    message(FATAL_ERROR "cross-compiled tests need -DMMISM_HOST_GOLDEN_DIR=<host build>/golden")
  endif()
  set(MMISM_GOLDEN_DIR ${MMISM_HOST_GOLDEN_DIR})
endif()

# mmism_add_gtest(NAME name SOURCES a.cpp ... [LIBS ...] [FIXTURES fixture...])
function(mmism_add_gtest)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;FIXTURES" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  # LIBS: the folder libraries the test needs (mmism_kernels, mmism_weights, mmism_geometry, mmism,
  # mmism_io, mmism_eval, ...), so an area builds and tests without the ones above it.
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} mmism_internal GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE MMISM_GOLDEN_DIR="${MMISM_GOLDEN_DIR}"
    MMISM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MMISM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_test(NAME ${T_NAME} COMMAND ${T_NAME})
  if(T_FIXTURES)
    set_tests_properties(${T_NAME} PROPERTIES FIXTURES_REQUIRED "${T_FIXTURES}")
  endif()
endfunction()

# mmism_add_golden(NAME fixture SCRIPT tools/.. ARGS ...): a Python step that writes goldens
# into ${MMISM_GOLDEN_DIR}/<fixture> before the tests that need them.
function(mmism_add_golden)
  cmake_parse_arguments(G "" "NAME;SCRIPT" "ARGS" ${ARGN})
  if(CMAKE_CROSSCOMPILING)  # the host build writes them
    return()
  endif()
  add_test(NAME golden_${G_NAME}
    COMMAND ${MMISM_PYTHON} ${CMAKE_SOURCE_DIR}/${G_SCRIPT} --out ${MMISM_GOLDEN_DIR}/${G_NAME} ${G_ARGS})
  set_tests_properties(golden_${G_NAME} PROPERTIES FIXTURES_SETUP ${G_NAME}
    ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools:${CMAKE_SOURCE_DIR}/weights_format")
endfunction()

file(GLOB MMISM_TEST_AREAS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(area ${MMISM_TEST_AREAS})
  get_filename_component(area_name ${area} NAME)
  if(CMAKE_CROSSCOMPILING AND NOT area_name IN_LIST MMISM_CROSS_TEST_AREAS)
    continue()
  endif()
  if(IS_DIRECTORY ${area} AND EXISTS ${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
