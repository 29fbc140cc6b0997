# Every numeric kernel: GEMM, convolution, activations, pooling, resize, grid sample, top-k, and
# the point ops (FPS, FPS-grid, ball query, three-NN, the shared-MLP layer).
# A portable x86-64 build compiles them once per ISA level, chosen at load (src/kernels/isa.h,
# tools/cmake/isa_dispatch.cmake); isa.cpp, which chooses, stays at the baseline.
if(MMISM_ISA_DISPATCH)
  mmism_isa_dispatch_library(mmism_kernels DEPS mmism_runtime BASELINE isa.cpp)
else()
  mmism_folder_library(mmism_kernels DEPS mmism_runtime)
endif()
# The point ops must reproduce the float32 distances of docs/model.md §8.5 bit for bit on every
# ISA: no contraction of their packet multiplies and adds into FMAs, whatever the global flags
# (GCC contracts by default, and on aarch64 it would turn them into fmla). tools/cross-arm64
# checks the aarch64 objects for it.
set_source_files_properties(ball_query.cpp fps.cpp fps_grid.cpp three_nn.cpp point_linear.cpp
  bilinear_gather.cpp xyz_linear_relu.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
