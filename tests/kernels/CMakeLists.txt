# Kernel tests: goldens from torch.nn.functional (golden_kernels.py), compared in gtests.
mmism_add_golden(NAME kernels SCRIPT tests/kernels/golden_kernels.py)
foreach(t conv2d elementwise sampling topk)
  mmism_add_gtest(NAME kernels_${t} SOURCES test_${t}.cpp LIBS mmism_kernels FIXTURES kernels)
endforeach()
mmism_add_gtest(NAME kernels_gemm SOURCES test_gemm.cpp LIBS mmism_kernels)
# The point ops against their oracles (no goldens: the oracles are exact re-statements of §8.5).
mmism_add_gtest(NAME kernels_point_ops SOURCES test_point_ops.cpp LIBS mmism_kernels)
# Interposes malloc: its own binary, no goldens needed.
mmism_add_gtest(NAME kernels_no_alloc SOURCES test_no_alloc.cpp ${CMAKE_SOURCE_DIR}/tests/common/alloc_counter.cpp LIBS mmism_kernels)
