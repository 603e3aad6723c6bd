#pragma once
// Input validation shared by all binding files: every bad array becomes a ValueError that names
// the argument and says what was received (dtype, shape, contiguity); file errors become OSError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <string>

namespace holoscene::bindings {

namespace py = pybind11;

inline std::string shape_str(const py::array& a) {
  std::ostringstream s;
  s << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  if (a.ndim() == 1) s << ",";
  s << ")";
  return s.str();
}

/// Runs f, turning the core's std::runtime_error (file I/O: a missing, unreadable or unwritable file) into
/// OSError; std::invalid_argument (a logic_error) still arrives as ValueError.
template <class F>
auto as_os_error(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::runtime_error& e) {
    PyErr_SetString(PyExc_OSError, e.what());
    throw py::error_already_set();
  }
}

inline std::string dtype_str(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

/// Throws ValueError unless `a` has dtype T.
template <class T>
void require_dtype(const py::array& a, const char* name) {
  if (!a.dtype().equal(py::dtype::of<T>()))  // equal, not identical: numpy may hold equal dtypes apart
    throw py::value_error(std::string(name) + " must have dtype " + py::str(py::dtype::of<T>()).cast<std::string>() +
                          ", got " + dtype_str(a));
}

/// Throws ValueError unless `a` is C-contiguous.
inline void require_c_contiguous(const py::array& a, const char* name) {
  if (!(a.flags() & py::array::c_style))
    throw py::value_error(std::string(name) + " must be C-contiguous (use numpy.ascontiguousarray), got strides that are not");
}

/// Throws ValueError unless a.ndim() is one of `ndims`.
inline void require_ndim(const py::array& a, const char* name, std::initializer_list<int> ndims, const char* expected) {
  for (int d : ndims)
    if (a.ndim() == d) return;
  throw py::value_error(std::string(name) + " must have shape " + expected + ", got " + shape_str(a));
}

/// Throws ValueError if the array has no elements.
inline void require_nonempty(const py::array& a, const char* name) {
  if (a.size() == 0) throw py::value_error(std::string(name) + " must not be empty, got shape " + shape_str(a));
}

/// An (H, W) or (H, W, 3) uint8 C-contiguous image.
inline void require_image_u8(const py::array& a, const char* name) {
  require_dtype<uint8_t>(a, name);
  require_ndim(a, name, {2, 3}, "(H, W) or (H, W, 3)");
  if (a.ndim() == 3 && a.shape(2) != 3)
    throw py::value_error(std::string(name) + " must have shape (H, W) or (H, W, 3), got " + shape_str(a));
  require_nonempty(a, name);
  require_c_contiguous(a, name);
}

/// An (N, cols) float64 C-contiguous array of points.
inline void require_points(const py::array& a, const char* name, int cols) {
  require_dtype<double>(a, name);
  if (a.ndim() != 2 || a.shape(1) != cols) {
    std::string expected = "(N, " + std::to_string(cols) + ")";
    throw py::value_error(std::string(name) + " must have shape " + expected + ", got " + shape_str(a));
  }
  require_c_contiguous(a, name);
}

}  // namespace holoscene::bindings
