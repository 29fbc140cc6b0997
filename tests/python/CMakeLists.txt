# pytest suite of the `mmism` Python module (tools/python), run by Debian's /usr/bin/python3:
# the point ops against tools/mmism_ref, Model.run against `mmism dump` bit for bit, threads and
# the GIL, bad inputs; and `import mmism` after `cmake --install` and `pip install tools`.
# Weights: the model_weights fixture of tests/model.
if(TARGET _mmism AND TARGET mmism_cli)
  set(W ${MMISM_GOLDEN_DIR}/model_weights)
  add_test(NAME python_module
    COMMAND ${MMISM_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python_module PROPERTIES FIXTURES_REQUIRED model_weights
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_SOURCE_DIR}/tools:${CMAKE_SOURCE_DIR}/weights_format;MMISM_CLI=$<TARGET_FILE:mmism_cli>;MMISM_WEIGHTS_DIR=${W};MMISM_TEST_WORK=${CMAKE_BINARY_DIR}/test_work/python")
  add_test(NAME python_install
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} ${MMISM_PYTHON}
      ${CMAKE_BINARY_DIR}/test_work/python_install ${W}/random.safetensors)
  set_tests_properties(python_install PROPERTIES FIXTURES_REQUIRED model_weights)
endif()
