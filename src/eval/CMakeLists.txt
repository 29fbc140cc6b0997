# Ground truth of a frame and the metrics of `mmism eval` (depth, labels, 3D box AP).
mmism_folder_library(mmism_eval DEPS mmism_io)
