#include "holoscene/context/relations.hpp"

#include <algorithm>
#include <cmath>

namespace holoscene::context {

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
