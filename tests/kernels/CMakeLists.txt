# Kernel tests: goldens from torch.nn.functional (golden_kernels.py), compared in gtests.
mmism_add_golden(NAME kernels SCRIPT tests/kernels/golden_kernels.py)
foreach(t conv2d elementwise sampling topk)
  mmism_add_gtest(NAME kernels_${t} SOURCES test_${t}.cpp LIBS mmism_kernels FIXTURES kernels)
endforeach()
mmism_add_gtest(NAME kernels_gemm SOURCES test_gemm.cpp LIBS mmism_kernels)
# The point ops against their oracles (no goldens: the oracles are exact re-statements of §8.5).
mmism_add_gtest(NAME kernels_point_ops SOURCES test_point_ops.cpp LIBS mmism_kernels)
# The BiFPN fusion against the plain loop of its definition (exact, no goldens).
mmism_add_gtest(NAME kernels_fusion SOURCES test_fusion.cpp LIBS mmism_kernels)
# The depth decoder's interleaved phase conv against the pixel-tile conv (bit for bit) and the
# plain direct conv (no goldens: both oracles run the same random weights).
mmism_add_gtest(NAME kernels_phase_conv SOURCES test_phase_conv.cpp LIBS mmism_kernels)
# The one-channel conv by row blocks against the flat one-channel tiles (bit for bit) and the
# plain direct conv.
mmism_add_gtest(NAME kernels_one_channel SOURCES test_one_channel.cpp LIBS mmism_kernels)
# The bottleneck block by bands of rows and by groups against the same block layer by layer (bit for bit)
# and the plain direct convs.
mmism_add_gtest(NAME kernels_bottleneck SOURCES test_bottleneck.cpp LIBS mmism_kernels)
# The stem conv by output rows against the blocked path's tiles (bit for bit) and the plain
# direct conv.
mmism_add_gtest(NAME kernels_stem SOURCES test_stem.cpp LIBS mmism_kernels)
# Interposes malloc: its own binary, no goldens needed.
mmism_add_gtest(NAME kernels_no_alloc SOURCES test_no_alloc.cpp ${CMAKE_SOURCE_DIR}/tests/common/alloc_counter.cpp LIBS mmism_kernels)
# The ISA level (src/kernels/isa.h); in a dispatching build also run with MMISM_ISA=avx2 and
# =sse, together with every kernel test (the same oracles and tolerances at each level), and the
# check that each variant object is self-contained.
mmism_add_gtest(NAME kernels_isa SOURCES test_isa.cpp LIBS mmism_kernels)
if(MMISM_ISA_DISPATCH)
  foreach(isa avx2 sse)
    foreach(t isa conv2d elementwise sampling topk gemm point_ops fusion phase_conv one_channel bottleneck stem)
      add_test(NAME kernels_${t}_at_${isa} COMMAND kernels_${t})
      set_tests_properties(kernels_${t}_at_${isa} PROPERTIES ENVIRONMENT MMISM_ISA=${isa})
      if(t MATCHES "^(conv2d|elementwise|sampling|topk)$")
        set_tests_properties(kernels_${t}_at_${isa} PROPERTIES FIXTURES_REQUIRED kernels)
      endif()
    endforeach()
  endforeach()
  get_target_property(isa_objects mmism_kernels MMISM_ISA_OBJECTS)
  add_test(NAME kernels_isa_variants COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_isa_variants.sh
    ${CMAKE_NM} ${CMAKE_OBJDUMP} ${CMAKE_READELF} $<TARGET_FILE:mmism_runtime> ${isa_objects})
  add_test(NAME kernels_isa_variants_selftest COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_isa_variants.sh
    --self-test ${CMAKE_NM} ${CMAKE_OBJDUMP} ${CMAKE_READELF} $<TARGET_FILE:mmism_runtime>
    "$<FILTER:$<TARGET_OBJECTS:mmism_kernels_avx512>,INCLUDE,/gemm\\.cpp>")
endif()
