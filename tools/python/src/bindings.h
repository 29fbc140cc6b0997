// The pieces of the _mmism extension, one file each: errors, model (Model, State, Result),
// frame reading, point ops, the trainer's fused losses. module.cpp calls them in this order.
#pragma once
#include <pybind11/pybind11.h>

namespace mmism::py_binding {

namespace py = pybind11;

void bind_errors(py::module_& m);
void bind_frame(py::module_& m);
void bind_model(py::module_& m);
void bind_point_ops(py::module_& m);
void bind_train_ops(py::module_& m);

}  // namespace mmism::py_binding
