# Every numeric kernel: GEMM, convolution, activations, pooling, resize, grid sample, top-k, and
# the point ops (FPS, FPS-grid, ball query, three-NN, the shared-MLP layer).
mmism_folder_library(mmism_kernels DEPS mmism_runtime)
# The point ops must reproduce the float32 distances of docs/model.md §8.5 bit for bit on every
# ISA: no contraction of their packet multiplies and adds into FMAs, whatever the global flags
# (GCC contracts by default, and on aarch64 it would turn them into fmla). tools/cross-arm64
# checks the aarch64 objects for it.
set_source_files_properties(ball_query.cpp fps.cpp fps_grid.cpp three_nn.cpp point_linear.cpp
  bilinear_gather.cpp xyz_linear_relu.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
