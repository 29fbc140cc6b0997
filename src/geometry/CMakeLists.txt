# Frames, back-projection, oriented boxes, point sampling and features of the 3D branch.
mmism_folder_library(mmism_geometry DEPS mmism_runtime)
