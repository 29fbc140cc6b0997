// Upright-frame boxes back to the world frame (docs/model.md §8.9, docs/data.md annotation
// form): centroid, box axes as the rows of R (axis 2 vertical), full lengths.
#pragma once
#include <array>

#include "src/geometry/oriented_box.h"
#include "src/geometry/upright_frame.h"

namespace mmism {

struct WorldBox {
  std::array<double, 3> centroid{};
  std::array<double, 9> axes{};  // row i = world direction of box axis i
  std::array<double, 3> lengths{};
};

WorldBox box_to_world(const OrientedBox& b, const UprightFrame& frame);
// Inverse for yaw-only world boxes (axis 2 vertical): heading from axis 0.
OrientedBox box_from_world(const WorldBox& w, const UprightFrame& frame);

}  // namespace mmism
