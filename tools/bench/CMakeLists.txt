find_package(benchmark REQUIRED)
file(GLOB MMISM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${MMISM_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(name STREQUAL "bench_panel" AND NOT TARGET mmism_io)  # MMISM_BUILD_IO=OFF
    continue()
  endif()
  add_executable(${name} ${src})
  if(name STREQUAL "bench_kernels")  # kernels only: builds without the other parts
    target_link_libraries(${name} PRIVATE mmism_kernels mmism_internal benchmark::benchmark)
  elseif(name STREQUAL "bench_panel")  # the I/O library's panel, with OpenCV
    target_link_libraries(${name} PRIVATE mmism_io mmism mmism_internal ${OpenCV_LIBS} benchmark::benchmark)
    target_include_directories(${name} PRIVATE ${OpenCV_INCLUDE_DIRS})
  else()
    target_link_libraries(${name} PRIVATE mmism mmism_internal benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE MMISM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  endif()
endforeach()
