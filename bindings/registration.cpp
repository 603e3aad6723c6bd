#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

// Bindings of the registration module (cpp/include/holoscene/registration/) are registered here.
void init_registration(py::module_& m) {
  (void)m;
}

}  // namespace holoscene::bindings
