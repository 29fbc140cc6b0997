# The folders are the dependency graph: every #include in the library and the CLI points down it.
add_test(NAME layout_includes
  COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py --root ${CMAKE_SOURCE_DIR})
add_test(NAME layout_includes_selftest
  COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.py --self-test)
