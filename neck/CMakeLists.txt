# The BiFPN neck.
mmism_folder_library(mmism_neck DEPS mmism_layers)
