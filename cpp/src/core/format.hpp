#pragma once
// Internal: numbers in error messages ("resolution must be > 0, got -0.05").
#include <sstream>
#include <string>

namespace holoscene::detail {

/// Shortest readable form of v with up to 10 significant digits.
inline std::string format_number(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace holoscene::detail
