# Tensors, .npy I/O, the thread team (kern::parallel), stage timer.
mmism_folder_library(mmism_runtime)
