#pragma once
// Internal: numbers in error messages ("resolution must be > 0, got -0.05").
#include <sstream>
#include <string>

namespace holoscene::detail {

/// Shortest readable form of v with up to `digits` significant digits (10; pass 7 for a float, whose
/// precision that is: 0.1f then reads "0.1", not "0.1000000015"). Integers up to 10 digits print exactly.
inline std::string format_number(double v, int digits = 10) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace holoscene::detail
