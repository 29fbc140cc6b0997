# Python tests of the PyTorch reference model (tools/mmism_ref) and the exporter (tools/export.py).
set(MMISM_REF_TESTS backbone_rgb state_dict_keys pose_decode preprocess_training export)
foreach(t ${MMISM_REF_TESTS})
  add_test(NAME reference_${t}
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(reference_${t} PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools:${CMAKE_SOURCE_DIR}/weights_format")
endforeach()
