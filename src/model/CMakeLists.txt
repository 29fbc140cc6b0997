# The 2D network, the 3D detector and the public Model: the only folder that knows the whole graph.
mmism_folder_library(mmism DEPS mmism_heads mmism_neck mmism_backbones mmism_geometry mmism_layers)
