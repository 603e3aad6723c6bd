#pragma once
// Array conversions shared by the context bindings (context.cpp, context_geometry.cpp).
#include <pybind11/numpy.h>

#include <Eigen/Core>
#include <string>

#include "array_checks.hpp"

namespace holoscene::bindings {

/// A float64 vector of length n (n < 0: any length) as an Eigen vector; ValueError naming `name` otherwise.
inline Eigen::VectorXd to_vector(const pybind11::array& a, const char* name, pybind11::ssize_t n) {
  require_dtype<double>(a, name);
  if (a.ndim() != 1 || (n >= 0 && a.shape(0) != n))
    throw pybind11::value_error(std::string(name) + " must have shape (" +
                                (n >= 0 ? std::to_string(n) : std::string("N")) + ",), got " + shape_str(a));
  auto r = a.unchecked<double, 1>();
  Eigen::VectorXd v(a.shape(0));
  for (pybind11::ssize_t i = 0; i < a.shape(0); ++i) v[i] = r(i);
  return v;
}

}  // namespace holoscene::bindings
