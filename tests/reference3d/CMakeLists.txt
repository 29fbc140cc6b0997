# Python tests of the 3D branch of the PyTorch reference (tools/mmism_ref: point_ops, pointnet2,
# voting, proposal, det3d), run by Debian's /usr/bin/python3.
foreach(t point_ops det3d)
  add_test(NAME reference3d_${t}
    COMMAND ${MMISM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.py)
  set_tests_properties(reference3d_${t} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/tools:${CMAKE_SOURCE_DIR}/weights_format")
endforeach()
