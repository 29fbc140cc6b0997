// mmism.Error (a ValueError): raised for every mmism::Error and every scene/frame reading error,
// with the C++ message (which names the file or argument at fault).
#include <pybind11/pybind11.h>

#include "tools/python/src/bindings.h"
#include "src/io/scene.h"
#include <mmism/mmism.h>

namespace mmism::py_binding {

void bind_errors(py::module_& m) {
  // Leaked on purpose: the exception type must outlive every translator call, including
  // those during interpreter shutdown.
  static auto* error = new py::exception<mmism::Error>(m, "Error", PyExc_ValueError);
  error->attr("__doc__") = py::str(
      "Bad input to mmism: a wrong array dtype or shape, a task the weights file lacks, a "
      "missing or corrupt file (the message names it), a closed Model. A ValueError.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const mmism::Error& e) {
      (*error)(e.what());
    } catch (const io::FrameError& e) {
      (*error)(e.what());
    } catch (const io::SceneError& e) {
      (*error)(e.what());
    }
  });
}

}  // namespace mmism::py_binding
