#pragma once
/// @file relations.hpp
/// Discrete spatial relations between two image boxes, and the box state x = (cu, cv, log h, log b) the
/// context model's particles live in (docs/equations.md, "Context model").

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

/// Same for boxes [x0, y0, x1, y1] (any consistent units).
Relation relation_of_boxes(const double* a, const double* b, double contain = 0.8);

}  // namespace holoscene::context
