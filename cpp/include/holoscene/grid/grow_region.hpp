#pragma once
/// @file grow_region.hpp
/// Region growing on a height map (used by the stereo ground segmentation, holoscene.grid.stereo).

#include <cstdint>

namespace holoscene::grid {

/// Region growing on a height map (height x width, row-major, NaN = no data): starting from the cells
/// where seeds != 0 (and the height is known), a 4-neighbour joins the region when its height differs
/// from the joining cell's by less than max_step. Writes 1 into `out` for region cells, 0 elsewhere.
/// @param heights  width * height heights (NaN or inf = unknown cell, never part of the region)
/// @param seeds    width * height flags, non-zero = seed cell
/// @param width    columns, > 0
/// @param height   rows, > 0
/// @param max_step largest height difference (exclusive) between two joined 4-neighbours; finite and > 0
/// @param out      width * height output flags (1 = region)
/// @throws std::invalid_argument if the map is empty or max_step is not finite and > 0
void grow_region(const float* heights, const uint8_t* seeds, int width, int height, double max_step, uint8_t* out);

}  // namespace holoscene::grid
