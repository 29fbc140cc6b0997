# The set-up scripts: tools/python-env selects OpenBLAS per process (system BLAS untouched),
# tools/setup's package groups keep clang and the cross compiler out of the default install,
# tools/build accepts a nested BUILD_DIR.
add_test(NAME setup_scripts
  COMMAND ${CMAKE_SOURCE_DIR}/tools/python-env ${CMAKE_CURRENT_SOURCE_DIR}/check_setup.py
    --repo ${CMAKE_SOURCE_DIR} --work ${CMAKE_BINARY_DIR}/test_work/setup_scripts)
