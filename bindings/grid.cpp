#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

// Bindings of the grid module (cpp/include/holoscene/grid/) are registered here.
void init_grid(py::module_& m) {
  (void)m;
}

}  // namespace holoscene::bindings
