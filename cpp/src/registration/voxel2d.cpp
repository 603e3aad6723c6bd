#include "holoscene/registration/voxel2d.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace holoscene::registration {

namespace {

/// Cell index of one coordinate; the cast is defined only inside int64's range.
std::int64_t cell_index(double v, double voxel) {
  const double c = std::floor(v / voxel);
  if (!std::isfinite(v) || !(std::fabs(c) < 9.2e18))
    throw std::invalid_argument("points must be finite and within 9.2e18 voxels of the origin");
  return static_cast<std::int64_t>(c);
}

}  // namespace

std::vector<std::size_t> voxel_first_indices(const double* xy, std::size_t n, double voxel) {
  if (!(voxel > 0) || !std::isfinite(voxel)) throw std::invalid_argument("voxel must be finite and > 0");
  // The same 64-bit key as the numpy reference (x cell in the high word, low 32 bits of the y cell), so two
  // cells that share a key merge there too. Open addressing, power-of-two table at most half full.
  std::size_t cap = 16;
  int bits = 4;
  while (cap < 2 * n) cap <<= 1, ++bits;
  std::vector<std::uint64_t> keys(cap);
  std::vector<unsigned char> used(cap, 0);  // bytes, not std::vector<bool>'s bits
  std::vector<std::size_t> keep;
  keep.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto kx = static_cast<std::uint64_t>(cell_index(xy[2 * i], voxel));
    const auto ky = static_cast<std::uint64_t>(cell_index(xy[2 * i + 1], voxel));
    const std::uint64_t key = (kx << 32) ^ (ky & 0xFFFFFFFFull);
    // Fibonacci hashing takes the product's top bits: lower ones do not depend on the key's high word (the x
    // cell), so every cell of a row would probe one chain.
    std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - bits));
    while (used[h] && keys[h] != key) h = (h + 1) & (cap - 1);
    if (!used[h]) {
      used[h] = 1;
      keys[h] = key;
      keep.push_back(i);
    }
  }
  return keep;
}

}  // namespace holoscene::registration
