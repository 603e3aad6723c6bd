#pragma once
/// @file memory.hpp
/// Process-wide memory budget: every buffer whose size comes from the input (grid cells, the SGM cost
/// volume, k-nearest-neighbour results) is checked against it before it is allocated, so a corrupt pose or
/// a typo in a parameter gives a clear error instead of std::bad_alloc or the OOM killer.

#include <cstdint>
#include <string>

namespace holoscene {

/// Default budget of one input-sized allocation: 4 GiB.
constexpr std::uint64_t kDefaultMemoryLimit = std::uint64_t(4) << 30;

/// Largest number of bytes one input-sized allocation may take. Starts at the environment variable
/// HOLOSCENE_MEMORY_LIMIT (bytes, or with a K/M/G/T suffix, powers of 1024) if set, else 4 GiB.
std::uint64_t memory_limit();

/// Sets the budget; 0 restores the default (HOLOSCENE_MEMORY_LIMIT or 4 GiB).
void set_memory_limit(std::uint64_t bytes);

/// Throws std::invalid_argument("<what> would need <bytes> bytes (<human>), over the memory limit ...") when
/// `bytes` (a double so that products of sizes cannot wrap) exceeds memory_limit().
void check_memory(const std::string& what, double bytes);

/// Parses "4294967296", "512M", "16G", "1.5T" into bytes; throws std::invalid_argument naming `name`.
std::uint64_t parse_bytes(const std::string& text, const std::string& name);

}  // namespace holoscene
