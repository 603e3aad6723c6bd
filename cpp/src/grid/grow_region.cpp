// Region growing on a height map (public API in holoscene/grid/grow_region.hpp).
#include "holoscene/grid/grow_region.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "../core/format.hpp"

namespace holoscene::grid {

void grow_region(const float* heights, const uint8_t* seeds, int width, int height, double max_step, uint8_t* out) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("heights must not be empty");
  if (!(max_step > 0) || !std::isfinite(max_step))
    throw std::invalid_argument("max_step must be finite and > 0, got " + holoscene::detail::format_number(max_step));
  const std::size_t n = std::size_t(width) * height;
  std::fill(out, out + n, uint8_t(0));
  std::vector<std::int64_t> queue;
  for (std::size_t i = 0; i < n; ++i)
    if (seeds[i] && std::isfinite(heights[i])) {
      out[i] = 1;
      queue.push_back(std::int64_t(i));
    }
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::int64_t i = queue[head];
    const int x = int(i % width), y = int(i / width);
    const float h = heights[i];
    const std::int64_t nb[4] = {x > 0 ? i - 1 : -1, x + 1 < width ? i + 1 : -1, y > 0 ? i - width : -1,
                                y + 1 < height ? i + width : -1};
    for (std::int64_t j : nb) {
      if (j < 0 || out[j]) continue;
      const float hj = heights[j];
      if (!std::isfinite(hj) || !(std::abs(double(hj) - double(h)) < max_step)) continue;
      out[j] = 1;
      queue.push_back(j);
    }
  }
}

}  // namespace holoscene::grid
