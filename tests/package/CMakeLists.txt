# find_package(mmism) from an installed prefix, used by separate C++ and C consumer projects.
add_test(NAME package_find_package
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_package.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
          ${MMISM_GOLDEN_DIR}/model_weights/random.safetensors $<BOOL:${MMISM_SHARED}>)
set_tests_properties(package_find_package PROPERTIES FIXTURES_REQUIRED model_weights)
