#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

// Bindings of the sim module (cpp/include/holoscene/sim/) are registered here.
void init_sim(py::module_& m) {
  (void)m;
}

}  // namespace holoscene::bindings
