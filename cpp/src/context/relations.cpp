#include "holoscene/context/relations.hpp"

#include <algorithm>
#include <cmath>

namespace holoscene::context {

Relation relation_of_boxes(const double* a, const double* b, double contain) {
  const double area_a = std::max(a[2] - a[0], 0.0) * std::max(a[3] - a[1], 0.0);
  const double area_b = std::max(b[2] - b[0], 0.0) * std::max(b[3] - b[1], 0.0);
  const double ix = std::max(std::min(a[2], b[2]) - std::max(a[0], b[0]), 0.0);
  const double iy = std::max(std::min(a[3], b[3]) - std::max(a[1], b[1]), 0.0);
  const double inter = ix * iy;
  if (area_a > 0 && inter >= contain * area_a && area_a <= area_b) return Relation::Inside;
  if (area_b > 0 && inter >= contain * area_b && area_b < area_a) return Relation::Around;
  const double cv_a = 0.5 * (a[1] + a[3]);
  if (cv_a < b[1]) return Relation::Above;  // image v grows downwards
  if (cv_a > b[3]) return Relation::Below;
  return Relation::Beside;
}

Relation relation_of_states(const double* a, const double* b, double contain) {
  double ba[4], bb[4];
  for (int k = 0; k < 2; ++k) {
    const double* s = k == 0 ? a : b;
    double* o = k == 0 ? ba : bb;
    const double h = std::exp(s[2]), w = std::exp(s[3]);
    o[0] = s[0] - 0.5 * w;
    o[1] = s[1] - 0.5 * h;
    o[2] = s[0] + 0.5 * w;
    o[3] = s[1] + 0.5 * h;
  }
  return relation_of_boxes(ba, bb, contain);
}

}  // namespace holoscene::context
