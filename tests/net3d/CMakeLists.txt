# The 3D branch (helper net3d): geometry and the whole branch vs the PyTorch reference
# (tools/mmism_ref/det3d.py) with random weights; the point ops vs their oracles are in tests/kernels.
mmism_add_golden(NAME net3d_golden SCRIPT tests/net3d/make_goldens.py)
mmism_add_gtest(NAME net3d_geometry SOURCES test_geometry.cpp LIBS mmism)
mmism_add_gtest(NAME net3d_golden_compare SOURCES test_det3d_golden.cpp LIBS mmism
  FIXTURES net3d_golden)
mmism_add_gtest(NAME net3d_no_alloc SOURCES test_no_alloc.cpp ${CMAKE_SOURCE_DIR}/tests/common/alloc_counter.cpp LIBS mmism FIXTURES net3d_golden)
mmism_add_gtest(NAME net3d_module_protocol SOURCES test_module_protocol.cpp LIBS mmism FIXTURES net3d_golden)
