find_package(benchmark REQUIRED)
file(GLOB MMISM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${MMISM_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  if(name STREQUAL "bench_kernels")  # kernels only: builds without the other parts
    target_link_libraries(${name} PRIVATE mmism_runtime mmism_internal benchmark::benchmark)
  elseif(name STREQUAL "bench_net2d")  # 2D network only
    target_link_libraries(${name} PRIVATE mmism_net2d mmism_internal benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE MMISM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  elseif(name STREQUAL "bench_net3d")  # 3D branch only
    target_link_libraries(${name} PRIVATE mmism_net3d mmism_internal benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE MMISM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  else()
    target_link_libraries(${name} PRIVATE mmism mmism_internal benchmark::benchmark)
  endif()
endforeach()
