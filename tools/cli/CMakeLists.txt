# The `mmism` command-line tool.
find_package(CLI11 REQUIRED)
file(GLOB MMISM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mmism_cli ${MMISM_CLI_SOURCES})
set_target_properties(mmism_cli PROPERTIES OUTPUT_NAME mmism RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(mmism_cli PRIVATE mmism_eval mmism_io mmism_internal CLI11::CLI11)
