# Kernel layers built from weights-file tensors (conv + BN loaders).
mmism_folder_library(mmism_layers DEPS mmism_kernels mmism_weights)
