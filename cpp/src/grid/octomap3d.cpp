#include "holoscene/grid/octomap3d.hpp"

#include <octomap/OcTree.h>
#include <octomap/octomap.h>

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "../core/format.hpp"
#include "holoscene/core/memory.hpp"
#include "octomap_insert.hpp"

namespace holoscene::grid {

namespace {

// OctoMap reports on stderr (std::cerr and fprintf) while it reads or writes a .bt file: "Reading binary
// octree type OcTree", " done.", and its errors. While this guard lives, file descriptor 2 points at a
// temporary file; said() returns what was printed, as " : OctoMap says: ..." for an error message
// (empty if nothing). If no temporary file can be made, nothing is redirected.
class StderrCapture {
 public:
  StderrCapture() {
    flush();
    tmp_ = std::tmpfile();
    if (tmp_) saved_ = ::dup(2);
    if (saved_ >= 0 && ::dup2(::fileno(tmp_), 2) < 0) {
      ::close(saved_);
      saved_ = -1;
    }
  }
  ~StderrCapture() {
    restore();
    if (tmp_) std::fclose(tmp_);
  }
  StderrCapture(const StderrCapture&) = delete;
  StderrCapture& operator=(const StderrCapture&) = delete;

  std::string said() {
    restore();
    std::string text;
    if (!tmp_) return text;
    std::rewind(tmp_);
    char buf[512];
    std::size_t got;
    while (text.size() < 4096 && (got = std::fread(buf, 1, sizeof buf, tmp_)) > 0) text.append(buf, got);
    while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
    // OctoMap echoes header tokens of the file: a non-UTF-8 byte there made Python raise UnicodeDecodeError
    // (without the path) instead of the OSError below
    for (char& c : text)
      if (static_cast<unsigned char>(c) >= 0x80 || (c < 0x20 && c != '\n' && c != '\t')) c = '?';
    return text.empty() ? text : ": OctoMap says: " + text;
  }

 private:
  static void flush() {
    std::fflush(stderr);
    std::cerr.flush();
  }
  void restore() {
    if (saved_ < 0) return;
    flush();
    ::dup2(saved_, 2);
    ::close(saved_);
    saved_ = -1;
  }
  std::FILE* tmp_ = nullptr;
  int saved_ = -1;
};

using holoscene::detail::format_number;

void apply_config(octomap::OcTree& t, const OctoMapConfig& c) {
  t.setProbHit(c.prob_hit);
  t.setProbMiss(c.prob_miss);
  t.setClampingThresMin(c.clamp_min);
  t.setClampingThresMax(c.clamp_max);
  t.setOccupancyThres(c.occupancy_threshold);
}


template <class Pred>
std::vector<double> centers_where(const octomap::OcTree& tree, Pred pred) {
  std::vector<double> out;
  const double res = tree.getResolution();
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!pred(*it)) continue;
    const unsigned depth = it.getDepth();
    if (depth == max_depth) {
      const octomap::point3d c = it.getCoordinate();
      out.insert(out.end(), {double(c.x()), double(c.y()), double(c.z())});
      continue;
    }
    // A pruned leaf covers 2^(max_depth - depth) finest voxels per axis: list them all.
    const int n = 1 << (max_depth - depth);
    const double size = it.getSize();
    const octomap::point3d c = it.getCoordinate();
    const double x0 = c.x() - size / 2 + res / 2, y0 = c.y() - size / 2 + res / 2, z0 = c.z() - size / 2 + res / 2;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) out.insert(out.end(), {x0 + i * res, y0 + j * res, z0 + k * res});
  }
  return out;
}
}  // namespace

struct OctoMap3D::Impl {
  std::unique_ptr<octomap::OcTree> tree;
  OctoMapConfig config;
  bool stale = false;  // leaves updated lazily: inner nodes not yet recomputed, tree not pruned

  octomap::OcTree& settled() {
    if (stale) {
      tree->updateInnerOccupancy();
      tree->prune();
      stale = false;
    }
    return *tree;
  }
};

// OctoMap keeps coordinates as float and keys as 16 bits: a voxel of 1e308 m made every centre infinite (found by
// fuzz_octomap_insert), one of 5e-324 m an infinite key factor. Voxels from a micrometre to 1000 km are accepted.
namespace {
constexpr double kMinResolution = 1e-6, kMaxResolution = 1e6;

bool resolution_ok(double r) { return r >= kMinResolution && r <= kMaxResolution; }  // false for NaN
}  // namespace

OctoMap3D::OctoMap3D(double resolution, const OctoMapConfig& config) : impl_(std::make_unique<Impl>()) {
  if (!resolution_ok(resolution))
    throw std::invalid_argument("resolution must be in [" + format_number(kMinResolution) + ", " +
                                format_number(kMaxResolution) + "] m, got " + format_number(resolution));
  config.validate();
  impl_->config = config;
  impl_->tree = std::make_unique<octomap::OcTree>(resolution);
  apply_config(*impl_->tree, config);
}

OctoMap3D::~OctoMap3D() = default;
OctoMap3D::OctoMap3D(OctoMap3D&&) noexcept = default;
OctoMap3D& OctoMap3D::operator=(OctoMap3D&&) noexcept = default;

OctoMap3D OctoMap3D::load(const std::string& path) {
  OctoMap3D m(0.1);
  m.read(path);
  return m;
}

void OctoMap3D::read(const std::string& path) {
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw std::runtime_error("cannot open OctoMap file '" + path + "' for reading");
    std::string first;
    std::getline(probe, first);
    if (first.rfind("# Octomap OcTree binary file", 0) != 0)
      throw std::runtime_error("'" + path + "' is not a binary OctoMap (.bt) file (bad header)");
  }
  auto tree = std::make_unique<octomap::OcTree>(0.1);
  std::ifstream in(path, std::ios::binary);
  StderrCapture octomap_output;
  // fail(), not only bad(): a read past the end of a truncated file sets failbit, and OctoMap then went on
  // with uninitialised child bytes (found under ASan, whose heap fill made such a file load "fine")
  if (!tree->readBinary(in) || in.fail())
    throw std::runtime_error("failed to read binary OctoMap file '" + path + "' (truncated or corrupt)" +
                             octomap_output.said());
  if (!resolution_ok(tree->getResolution()))
    throw std::runtime_error("'" + path + "': the file's resolution " + format_number(tree->getResolution()) +
                             " m is outside [" + format_number(kMinResolution) + ", " + format_number(kMaxResolution) +
                             "] m");
  // A .bt file stores the tree only (no sensor model): this map's model applies to the loaded tree.
  apply_config(*tree, impl_->config);
  impl_->tree = std::move(tree);
  impl_->stale = false;
}

void OctoMap3D::write(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot open '" + path + "' for writing");
  StderrCapture octomap_output;
  if (!impl_->settled().writeBinary(out))
    throw std::runtime_error("failed to write OctoMap to '" + path + "'" + octomap_output.said());
  out.flush();
  if (!out) throw std::runtime_error("failed to write OctoMap to '" + path + "' (I/O error)");
}

namespace {
/// The checked cloud, its origin and OctoMap's max range (-1: none) of an insert_cloud call. OctoMap's keys span
/// +-32768 voxels around the world origin; a coordinate outside that range was dropped by OctoMap with one warning
/// line per ray, so an origin, or an end point the ray really reaches (within max_range), outside it is an error.
octomap::Pointcloud checked_cloud(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin,
                                  double& max_range, double resolution) {
  if (!sensor_origin.allFinite()) throw std::invalid_argument("sensor_origin must be finite");
  if (std::isnan(max_range)) throw std::invalid_argument("max_range must not be NaN");
  max_range = (max_range > 0 && std::isfinite(max_range)) ? max_range : -1.0;
  const double extent = 32767.0 * resolution;
  const std::string range = " within +-" + format_number(extent) + " m of the world origin (OctoMap's key range at " +
                            format_number(resolution) + " m voxels)";
  if (sensor_origin.cwiseAbs().maxCoeff() >= extent) throw std::invalid_argument("sensor_origin must lie" + range);
  octomap::Pointcloud cloud;
  cloud.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      throw std::invalid_argument("points must be finite, got a non-finite value in row " + std::to_string(i));
    if (std::max({std::abs(x), std::abs(y), std::abs(z)}) >= extent &&
        (max_range < 0 || (Eigen::Vector3d(x, y, z) - sensor_origin).norm() <= max_range))
      throw std::invalid_argument("points must lie" + range + ", got row " + std::to_string(i));
    cloud.push_back(float(x), float(y), float(z));
  }
  return cloud;
}

/// The memory budget of one insertion (holoscene::check_memory), checked before the tree is touched. The voxels a
/// cloud can touch are at most the sum over its rays of the keys a ray steps through (|dk_x| + |dk_y| + |dk_z| + 1)
/// and at most the key box of the origin and the reached ends; each may become a leaf. The inner nodes of a
/// coarser level are bounded the same way at that level's node size (the rays' steps halve per level, the box's
/// nodes shrink by 8). Leaves ~32 bytes (node + allocator header), inner nodes ~112 (node + its 8 child
/// pointers), plus the casting's transient: the bitmap over the box, or, for a box too large for it, OctoMap's
/// own hash sets of keys (~48 bytes a voxel). Measured: 1.1 (sparse long rays) to 4 (depth frames) times the
/// resident memory the insertion then took.
// OctoMap's KeyRay holds 100000 keys (KeyRay::maxSize, private) and addKey checks only with assert: a longer ray
// wrote past the buffer and corrupted the heap (found by fuzz_octomap_insert, in OctoMap's own insertPointCloud
// too). The DDA adds one key per step; the key steps of a ray are computed here in double, OctoMap's in float, so
// each axis may differ by one.
constexpr double kMaxRaySteps = 100000.0 - 3.0;

/// The end a ray reaches (cut at max_range > 0, as OctoMap cuts it) and the key steps from the origin to it.
double ray_key_steps(const Eigen::Vector3d& origin, Eigen::Vector3d& end, double max_range, double resolution) {
  const double len = (end - origin).norm();
  if (max_range > 0 && len > max_range) end = origin + (end - origin) * (max_range / len);  // free only
  double steps = 0.0;
  for (int a = 0; a < 3; ++a) steps += std::abs(std::floor(end[a] / resolution) - std::floor(origin[a] / resolution));
  return steps;
}

std::string too_long(const std::string& what, double steps, double resolution) {
  return what + " crosses " + format_number(steps) + " voxels of " + format_number(resolution) +
         " m; OctoMap casts at most " + format_number(kMaxRaySteps) + " a ray (give a max_range or a coarser "
         "resolution)";
}

void check_insert_memory(const octomap::Pointcloud& cloud, const Eigen::Vector3d& origin, double max_range,
                         double resolution) {
  constexpr int kDepth = 16;  // OctoMap's tree depth: keys of 16 bits per axis
  auto key = [&](double c) { return std::floor(c / resolution); };
  const double ko[3] = {key(origin.x()), key(origin.y()), key(origin.z())};
  double lo[3] = {ko[0], ko[1], ko[2]}, hi[3] = {ko[0], ko[1], ko[2]}, ray_steps = 0.0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    Eigen::Vector3d e(cloud[i].x(), cloud[i].y(), cloud[i].z());
    const double steps = ray_key_steps(origin, e, max_range, resolution);
    if (steps > kMaxRaySteps)
      throw std::invalid_argument(too_long("points row " + std::to_string(i) + ": its ray from sensor_origin", steps,
                                           resolution));
    ray_steps += steps;
    for (int a = 0; a < 3; ++a) {
      const double k = key(e[a]);
      lo[a] = std::min(lo[a], k - 1), hi[a] = std::max(hi[a], k + 1);  // a DDA step may round one key past
    }
  }
  const double n = double(cloud.size());
  auto nodes_at = [&](int depth) {  // nodes of that depth overlapping the key box
    const double size = std::ldexp(1.0, kDepth - depth);
    double count = 1.0;
    for (int a = 0; a < 3; ++a) count *= std::floor(hi[a] / size) - std::floor(lo[a] / size) + 1;
    return count;
  };
  // a ray stepping s keys crosses at most s / 2^l + 4 nodes of a level 2^l keys wide (+1 its start, +3 rounding)
  const double box = nodes_at(kDepth), voxels = std::min(ray_steps + 4 * n, box);
  double inner = 0.0;
  for (int d = 0; d < kDepth; ++d)
    inner += std::min(nodes_at(d), ray_steps / std::ldexp(1.0, kDepth - d) + 4 * n);
  const double transient = box <= double(std::size_t(1) << 27) ? box / 8 : 48.0 * voxels;
  check_memory("OctoMap3D.insert_cloud of " + std::to_string(cloud.size()) + " points from sensor_origin (up to " +
                   format_number(voxels) + " voxels of " + format_number(resolution) + " m touched; max_range " +
                   (max_range > 0 ? format_number(max_range) : std::string("none")) + ")",
               32.0 * voxels + 112.0 * inner + transient + 32.0 * n);
}
}  // namespace

void OctoMap3D::insert_cloud(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin, double max_range) {
  double mr = max_range;
  const octomap::Pointcloud cloud = checked_cloud(xyz, n, sensor_origin, mr, impl_->tree->getResolution());
  check_insert_memory(cloud, sensor_origin, mr, impl_->tree->getResolution());
  const octomap::point3d origin(sensor_origin.x(), sensor_origin.y(), sensor_origin.z());
  if (insert_cloud_lazily(*impl_->tree, cloud, origin, mr)) {
    impl_->stale = true;
  } else {  // the rays span too large a box for the bitmap: OctoMap's own insertion
    impl_->settled().insertPointCloud(cloud, origin, mr);
  }
}

void OctoMap3D::check_insert(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin,
                             double max_range) const {
  double mr = max_range;
  const octomap::Pointcloud cloud = checked_cloud(xyz, n, sensor_origin, mr, impl_->tree->getResolution());
  check_insert_memory(cloud, sensor_origin, mr, impl_->tree->getResolution());
}

void OctoMap3D::insert_cloud_octomap(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin,
                                     double max_range) {
  double mr = max_range;
  const octomap::Pointcloud cloud = checked_cloud(xyz, n, sensor_origin, mr, impl_->tree->getResolution());
  check_insert_memory(cloud, sensor_origin, mr, impl_->tree->getResolution());
  impl_->settled().insertPointCloud(cloud, octomap::point3d(sensor_origin.x(), sensor_origin.y(), sensor_origin.z()), mr);
}

void OctoMap3D::insert_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& end, double max_range) {
  if (!origin.allFinite() || !end.allFinite()) throw std::invalid_argument("origin and end must be finite");
  if (std::isnan(max_range)) throw std::invalid_argument("max_range must not be NaN");  // as insert_cloud
  const double mr = (max_range > 0 && std::isfinite(max_range)) ? max_range : -1.0;
  const double extent = 32767.0 * impl_->tree->getResolution();  // OctoMap dropped such a ray without a word
  const std::string range = " within +-" + format_number(extent) + " m of the world origin (OctoMap's key range)";
  if (origin.cwiseAbs().maxCoeff() >= extent) throw std::invalid_argument("origin must lie" + range);
  if (end.cwiseAbs().maxCoeff() >= extent && (mr < 0 || (end - origin).norm() <= mr))
    throw std::invalid_argument("end must lie" + range);
  Eigen::Vector3d reached = end;
  const double steps = ray_key_steps(origin, reached, mr, impl_->tree->getResolution());
  if (steps > kMaxRaySteps) throw std::invalid_argument(too_long("the ray", steps, impl_->tree->getResolution()));
  impl_->settled().insertRay(octomap::point3d(origin.x(), origin.y(), origin.z()), octomap::point3d(end.x(), end.y(), end.z()), mr);
}

std::vector<double> OctoMap3D::occupancy(const double* xyz, std::size_t n) const {
  std::vector<double> out(n, std::numeric_limits<double>::quiet_NaN());
  const auto& tree = impl_->settled();
  for (std::size_t i = 0; i < n; ++i) {
    const double x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    octomap::OcTreeKey key;
    if (!tree.coordToKeyChecked(octomap::point3d(x, y, z), key)) continue;
    const octomap::OcTreeNode* node = tree.search(key);
    if (node) out[i] = node->getOccupancy();
  }
  return out;
}

std::vector<double> OctoMap3D::occupied_centers() const {
  const auto& tree = impl_->settled();
  return centers_where(tree, [&](const octomap::OcTreeNode& nd) { return tree.isNodeOccupied(nd); });
}

std::vector<double> OctoMap3D::free_centers() const {
  const auto& tree = impl_->settled();
  return centers_where(tree, [&](const octomap::OcTreeNode& nd) { return !tree.isNodeOccupied(nd); });
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> OctoMap3D::bounds() const {
  const auto& tree = impl_->settled();
  if (tree.size() == 0) return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  return {Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

double OctoMap3D::resolution() const { return impl_->tree->getResolution(); }
std::size_t OctoMap3D::size() const { return impl_->settled().size(); }
std::size_t OctoMap3D::num_leaves() const { return impl_->settled().getNumLeafNodes(); }
double OctoMap3D::occupancy_threshold() const { return impl_->tree->getOccupancyThres(); }
OctoMapConfig OctoMap3D::config() const { return impl_->config; }

void OctoMapConfig::validate() const {
  SensorProbabilities::validate();
  if (!(occupancy_threshold > 0 && occupancy_threshold < 1))
    throw std::invalid_argument("occupancy_threshold must be in (0, 1), got " + format_number(occupancy_threshold));
}

}  // namespace holoscene::grid
