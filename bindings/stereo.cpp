#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

// Bindings of the stereo module (cpp/include/holoscene/stereo/) are registered here.
void init_stereo(py::module_& m) {
  (void)m;
}

}  // namespace holoscene::bindings
