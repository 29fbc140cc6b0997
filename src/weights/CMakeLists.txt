# The weights file (safetensors) reader, its config and `mmism info` summary. No kernels: the
# fuzz targets (tests/fuzz) build these sources on their own.
mmism_folder_library(mmism_weights DEPS mmism_runtime)
