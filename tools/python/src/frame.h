// mmism.Frame: one input frame as numpy arrays (what read_frame returns and Model.run takes).
#pragma once
#include <pybind11/pybind11.h>

#include <string>

namespace mmism::py_binding {

namespace py = pybind11;

struct PyFrame {
  std::string image_id;
  double timestamp = 0;
  py::object rgb = py::none();         // uint8 (H, W, 3)
  py::object depth = py::none();       // float32 (H, W) metres, 0 = missing; None without LiDAR
  py::object confidence = py::none();  // uint8 (H, W) or None
  py::object K = py::none();           // (fx, fy, cx, cy) of the H x W image
  py::object pose = py::none();        // float64 (4, 4) camera->world, or None
};

}  // namespace mmism::py_binding
