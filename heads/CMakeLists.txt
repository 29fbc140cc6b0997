# Depth, segmentation, pose (+ decode), ego-motion, fusion, voting, proposals, box decode / NMS.
# The vote aggregation of the proposal module is a PointNet++ set abstraction (backbones/).
mmism_folder_library(mmism_heads DEPS mmism_backbones mmism_geometry mmism_layers)
