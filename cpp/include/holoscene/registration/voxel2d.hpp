#pragma once
/// @file voxel2d.hpp
/// Voxel downsampling of 2D points (the laser odometry's local map): the first point of every square cell.

#include <cstddef>
#include <vector>

namespace holoscene::registration {

/// Rows of the points to keep, ascending: the first point of every `voxel`-sized cell (cell of a point:
/// floor(x / voxel), floor(y / voxel)). Points are `n` rows of x y. Throws std::invalid_argument for a
/// voxel <= 0 or non-finite, or a point that is not finite or whose cell index does not fit in int64.
std::vector<std::size_t> voxel_first_indices(const double* xy, std::size_t n, double voxel);

}  // namespace holoscene::registration
