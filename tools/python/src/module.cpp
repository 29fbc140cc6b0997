// The _mmism extension module; tools/python/mmism/__init__.py re-exports it as `mmism`.
#include "tools/python/src/bindings.h"

PYBIND11_MODULE(_mmism, m) {
  m.doc() = "mmism: the C++ scene-understanding library (depth, ADE20K labels, poses, 3D boxes)";
  using namespace mmism::py_binding;
  bind_errors(m);
  bind_frame(m);
  bind_model(m);
  bind_point_ops(m);
  bind_train_ops(m);
}
