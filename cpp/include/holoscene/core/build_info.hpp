#pragma once
/// @file build_info.hpp
/// Versions of the libraries the core was built against, each proven by a tiny real call.

#include <string>
#include <vector>

namespace holoscene {

/// One linked dependency: its name, version, and the result of a small call into it.
struct DependencyInfo {
  std::string name;     ///< "Eigen", "OpenCV", "OctoMap", "PCL" (if with_pcl()), "AprilTag", "OpenMP"
  std::string version;  ///< version string reported by the library's headers
  bool call_ok;         ///< true when the probe call returned the expected value
  std::string detail;   ///< what the probe call computed
};

/// holoscene's own version ("MAJOR.MINOR.PATCH").
std::string version();

/// Whether the core was built with PCL (CMake option HOLOSCENE_WITH_PCL; off in the aarch64 build).
/// Without it the point-cloud module is absent and probe_dependencies() lists no "PCL".
bool with_pcl();

/// Runs one small real call into each dependency and reports the outcome.
std::vector<DependencyInfo> probe_dependencies();

}  // namespace holoscene
