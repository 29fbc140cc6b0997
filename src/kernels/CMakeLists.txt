# Every numeric kernel: GEMM, convolution, activations, pooling, resize, grid sample, top-k, and
# the point ops (FPS, FPS-grid, ball query, three-NN, the shared-MLP layer).
mmism_folder_library(mmism_kernels DEPS mmism_runtime)
