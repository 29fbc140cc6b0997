# The `mmism` command-line tool: the executable (core only) and mmism-io.so, the plugin with the
# subcommands that need OpenCV / PCL (tools/cli/io_commands.h says why they are apart).
find_package(CLI11 REQUIRED)
include(GNUInstallDirs)

add_library(mmism_cli_io MODULE cmd_run.cpp cmd_eval.cpp cmd_synth.cpp cmd_dump.cpp run_output_dir.cpp
  suggest.cpp io_plugin.cpp)  # suggest: "did you mean" for scene and task names
# Hidden: the plugin exports only its table (io_plugin.cpp), not its copy of the core.
set_target_properties(mmism_cli_io PROPERTIES OUTPUT_NAME mmism-io PREFIX "" SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(mmism_cli_io PRIVATE mmism_eval mmism_io mmism_internal)

add_executable(mmism_cli main.cpp cmd_bench.cpp cmd_bench_contend.cpp cmd_info.cpp cmd_verify.cpp
  suggest.cpp io_loader.cpp)
set_target_properties(mmism_cli PROPERTIES OUTPUT_NAME mmism RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The install tree keeps the plugin in <libdir>/mmism; the executable finds it relative to itself.
file(RELATIVE_PATH MMISM_IO_PLUGIN_RELDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/mmism)
target_compile_definitions(mmism_cli PRIVATE MMISM_IO_PLUGIN_RELDIR="${MMISM_IO_PLUGIN_RELDIR}")
# mmism_io only for its atomic file writer (bench --json); --as-needed keeps OpenCV and PCL, which
# that part does not use, out of the executable's shared-library list.
target_link_libraries(mmism_cli PRIVATE mmism_io mmism_internal CLI11::CLI11 ${CMAKE_DL_LIBS})
target_link_options(mmism_cli PRIVATE -Wl,--as-needed)
add_dependencies(mmism_cli mmism_cli_io)  # building `mmism` builds the whole tool
