# The public API an app ships (included from the top-level CMakeLists.txt after the core and,
# when MMISM_BUILD_IO, the I/O targets are defined): the C API in the core, the shared-library
# option, the installed mmism::io frame reader, and install + package config.
#
#   MMISM_SHARED=ON  builds libmmism.so (target mmism_shared, exported as mmism::mmism) from the
#   core with hidden visibility: only MMISM_API symbols are exported and a consumer needs nothing
#   but the public headers. The static part libraries stay for the tests, benchmarks and CLI.

# The C API (src/model/mmism_c.cpp) is part of the mmism library itself.

set(MMISM_PUBLIC_INCLUDES $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set(MMISM_INSTALL_TARGETS ${MMISM_CORE_TARGETS})
if(MMISM_SHARED)
  get_target_property(mmism_api_sources mmism SOURCES)
  add_library(mmism_shared SHARED ${mmism_api_sources})
  set_target_properties(mmism_shared PROPERTIES OUTPUT_NAME mmism EXPORT_NAME mmism
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(mmism_shared PUBLIC ${MMISM_PUBLIC_INCLUDES}
    PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
  target_compile_definitions(mmism_shared PRIVATE ${MMISM_CORE_DEFS})
  target_link_libraries(mmism_shared PRIVATE ${MMISM_CORE_PARTS}
    Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
  # Nothing but the public API leaves the .so: the static parts' symbols stay inside.
  target_link_options(mmism_shared PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
  set(MMISM_INSTALL_TARGETS mmism_shared)
endif()

# mmism::io: mmism/frame_io.h over the scene reader of src/io (OpenCV private). It compiles the
# scene reader's sources itself so the installed library needs no internal target; shared
# (hidden, like the core) with MMISM_SHARED, so that a consumer needs no OpenCV either.
if(MMISM_BUILD_IO)
  file(GLOB mmism_frame_io_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/io/scene_*.cpp
    ${PROJECT_SOURCE_DIR}/src/io/file_probe.cpp ${PROJECT_SOURCE_DIR}/src/io/image_read.cpp)
  if(MMISM_SHARED)
    add_library(mmism_frame_io SHARED ${PROJECT_SOURCE_DIR}/src/io/frame_io.cpp ${mmism_frame_io_sources})
    set_target_properties(mmism_frame_io PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  else()
    add_library(mmism_frame_io STATIC ${PROJECT_SOURCE_DIR}/src/io/frame_io.cpp ${mmism_frame_io_sources})
  endif()
  set_target_properties(mmism_frame_io PROPERTIES EXPORT_NAME io)
  target_include_directories(mmism_frame_io PUBLIC ${MMISM_PUBLIC_INCLUDES}
    PRIVATE ${PROJECT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
  if(MMISM_SHARED)
    target_link_libraries(mmism_frame_io PUBLIC mmism_shared)
  else()
    target_link_libraries(mmism_frame_io PUBLIC mmism)
  endif()
  target_link_libraries(mmism_frame_io PRIVATE ${OpenCV_LIBS}
    $<BUILD_INTERFACE:Eigen3::Eigen> $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
  add_library(mmism::io ALIAS mmism_frame_io)
  list(APPEND MMISM_INSTALL_TARGETS mmism_frame_io)
  if(TARGET mmism_cli)
    install(TARGETS mmism_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    install(TARGETS mmism_cli_io LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/mmism)
  endif()
endif()

include(CMakePackageConfigHelpers)
install(TARGETS ${MMISM_INSTALL_TARGETS} EXPORT mmismTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# Only the public headers: version.h, mmism.h, mmism_c.h, frame_io.h.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/mmism DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT mmismTargets NAMESPACE mmism:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
# What the package config must find for a consumer: nothing for the shared library; for the
# static libraries, OpenMP (the core's link interface) and, with mmism::io, OpenCV.
set(MMISM_CONFIG_SHARED ${MMISM_SHARED})
set(MMISM_CONFIG_IO ${MMISM_BUILD_IO})
configure_package_config_file(${PROJECT_SOURCE_DIR}/tools/cmake/mmismConfig.cmake.in
  ${PROJECT_BINARY_DIR}/mmismConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mmismConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mmismConfig.cmake ${PROJECT_BINARY_DIR}/mmismConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/mmism)
