#include <pybind11/stl.h>

#include "holoscene/core/build_info.hpp"
#include "holoscene/core/memory.hpp"
#include "holoscene/core/threads.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

void init_core(py::module_& m) {
  m.def("set_num_threads", &holoscene::set_num_threads, py::arg("n"),
        "Set the thread count of holoscene's C++ kernels (0: all cores; n in [0, 1024]).");
  m.def("get_num_threads", &holoscene::get_num_threads, "Thread count of holoscene's C++ kernels.");
  m.def("hardware_threads", &holoscene::hardware_threads, "Number of hardware threads of this machine.");
  m.def("set_memory_limit", &holoscene::set_memory_limit, py::arg("bytes"),
        "Budget in bytes of one input-sized allocation (0: the default, HOLOSCENE_MEMORY_LIMIT or 4 GiB).");
  m.def("memory_limit", &holoscene::memory_limit, "Budget in bytes of one input-sized allocation.");
  m.def("parse_bytes", &holoscene::parse_bytes, py::arg("text"), py::arg("name"),
        "Bytes of '4294967296', '512M', '16G' (ValueError naming `name` otherwise).");
  m.def("version", &holoscene::version, "Version of the C++ core.");
  m.def("probe_dependencies", [] {
    py::list out;
    for (const auto& d : holoscene::probe_dependencies()) {
      py::dict row;
      row["name"] = d.name;
      row["version"] = d.version;
      row["call_ok"] = d.call_ok;
      row["detail"] = d.detail;
      out.append(row);
    }
    return out;
  }, "Run one small real call into each linked C++ dependency; list of dicts (name, version, call_ok, detail).");
}

}  // namespace holoscene::bindings
