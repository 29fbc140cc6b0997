# RegNetX-400MF, the sparse-depth backbone, PointNet++ set abstraction / feature propagation.
mmism_folder_library(mmism_backbones DEPS mmism_layers)
