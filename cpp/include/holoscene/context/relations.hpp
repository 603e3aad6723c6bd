#pragma once
/// @file relations.hpp
/// Discrete spatial relations between two image boxes, and the box state x = (cu, cv, log h, log b) the
/// context model's particles live in (docs/equations.md, "Context model").

#include <algorithm>

namespace holoscene::context {

/// Relation of box A to box B (exclusive, tested in this order; equations.md defines each).
enum class Relation : int { Inside = 0, Around = 1, Above = 2, Below = 3, Beside = 4 };

/// Number of relations (the length of a relation potential table).
inline constexpr int kNumRelations = 5;

/// Dimension of a box state: centre u, centre v (image-normalised), log height, log width.
inline constexpr int kStateDim = 4;

/// Relation of the box of state `a` to the box of state `b` (each kStateDim doubles). A is Inside B when at
/// least `contain` (0.8) of A's area lies in B and A is not larger than B, Around when the same holds with the
/// roles swapped, Above when A's centre is above B's top edge, Below when it is below B's bottom edge, else
/// Beside.
Relation relation_of_states(const double* a, const double* b, double contain = 0.8);

/// Same for boxes [x0, y0, x1, y1] (any consistent units). Inline: the message product calls it per pair.
inline Relation relation_of_boxes(const double* a, const double* b, double contain = 0.8) {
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

}  // namespace holoscene::context
