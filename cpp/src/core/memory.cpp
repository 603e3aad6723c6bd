#include "holoscene/core/memory.hpp"

#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace holoscene {
namespace {

std::uint64_t default_limit() {
  const char* env = std::getenv("HOLOSCENE_MEMORY_LIMIT");
  if (env == nullptr || *env == '\0') return kDefaultMemoryLimit;
  return parse_bytes(env, "HOLOSCENE_MEMORY_LIMIT");
}

std::atomic<std::uint64_t>& limit_storage() {
  static std::atomic<std::uint64_t> limit{default_limit()};
  return limit;
}

std::string human(double bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (bytes >= 1024.0 && u < 6) {
    bytes /= 1024.0;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g %s", bytes, units[u]);
  return buf;
}

}  // namespace

std::uint64_t memory_limit() { return limit_storage().load(); }

void set_memory_limit(std::uint64_t bytes) { limit_storage().store(bytes == 0 ? default_limit() : bytes); }

void check_memory(const std::string& what, double bytes) {
  const std::uint64_t limit = memory_limit();
  if (!(bytes <= double(limit))) {  // also catches NaN
    char exact[32];
    std::snprintf(exact, sizeof exact, "%.0f", bytes);
    throw std::invalid_argument(what + " would need " + exact + " bytes (" + human(bytes) +
                                "), over the memory limit of " + human(double(limit)) +
                                " (raise it with holoscene.set_memory_limit, --memory-limit or "
                                "HOLOSCENE_MEMORY_LIMIT)");
  }
}

std::uint64_t parse_bytes(const std::string& text, const std::string& name) {
  const char* s = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  double scale = 1.0;
  if (end != s && *end != '\0') {
    switch (std::toupper(static_cast<unsigned char>(*end))) {
      case 'K': scale = 1024.0; break;
      case 'M': scale = 1024.0 * 1024; break;
      case 'G': scale = 1024.0 * 1024 * 1024; break;
      case 'T': scale = 1024.0 * 1024 * 1024 * 1024; break;
      default: scale = 0.0;
    }
    ++end;
    if (*end == 'i' || *end == 'I') ++end;  // "16GiB"
    if (*end == 'b' || *end == 'B') ++end;
  }
  const double bytes = v * scale;
  if (end == s || *end != '\0' || scale == 0.0 || !std::isfinite(bytes) || bytes < 1.0 || bytes > 9.2e18)
    throw std::invalid_argument(name + " must be a positive number of bytes (e.g. 4294967296, 512M, 16G), got '" +
                                text + "'");
  return static_cast<std::uint64_t>(bytes);
}

}  // namespace holoscene
