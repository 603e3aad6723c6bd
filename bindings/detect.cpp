#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

// Bindings of the detect module (cpp/include/holoscene/detect/) are registered here.
void init_detect(py::module_& m) {
  (void)m;
}

}  // namespace holoscene::bindings
