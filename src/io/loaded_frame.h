// A frame read by the scene reader (src/io/scene.h) as the mmism::Frame the model runs on.
#pragma once
#include <vector>

#include <mmism/mmism.h>
#include "src/io/scene.h"

namespace mmism::io {

// Points into f's buffers. A frame without depth gets an all-missing sparse grid, kept in
// `empty_grid` (the network then works from RGB alone). Defined in frame_io.cpp.
Frame as_model_frame(const LoadedFrame& f, std::vector<float>& empty_grid);

}  // namespace mmism::io
