#pragma once
/// @file octomap3d.hpp
/// 3D probabilistic occupancy map backed by OctoMap's OcTree (hidden behind a pimpl).

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

#include "holoscene/grid/sensor_model.hpp"

namespace holoscene::grid {

/// OctoMap's sensor model (the probabilities the 2D grid uses too) and occupancy threshold.
struct OctoMapConfig : SensorProbabilities {
  double occupancy_threshold = 0.5;    ///< a node is occupied above this probability

  /// Throws std::invalid_argument naming the field (SensorProbabilities::validate, occupancy_threshold in (0, 1)).
  void validate() const;
};

/// A 3D occupancy octree (OctoMap). Movable, not copyable.
class OctoMap3D {
 public:
  /// Empty map with the given leaf size in metres, in [1e-6, 1e6] (std::invalid_argument otherwise: OctoMap's
  /// float coordinates and 16-bit keys hold nothing sensible beyond).
  explicit OctoMap3D(double resolution, const OctoMapConfig& config = OctoMapConfig());
  ~OctoMap3D();
  OctoMap3D(OctoMap3D&&) noexcept;
  OctoMap3D& operator=(OctoMap3D&&) noexcept;
  OctoMap3D(const OctoMap3D&) = delete;
  OctoMap3D& operator=(const OctoMap3D&) = delete;

  /// Reads a binary `.bt` file (OcTree::readBinary) with the default sensor model (a .bt file stores no
  /// sensor model). Throws std::runtime_error naming the path on failure.
  static OctoMap3D load(const std::string& path);

  /// Inserts a point cloud (n points, xyz interleaved) seen from sensor_origin: free along every ray,
  /// occupied at the end points; rays longer than max_range (if > 0) are truncated and only clear space.
  /// Before the tree is touched, the nodes the cloud can add (and the casting's buffers) are checked against
  /// the memory budget (holoscene::check_memory; see check_insert).
  /// Each voxel is updated once per cloud, hits over misses: the voxels of OcTree::insertPointCloud, the
  /// same leaf values, found by casting the rays into a bitmap on holoscene's threads and updated lazily
  /// (inner nodes and pruning are settled before the next query, write or single-ray insertion).
  void insert_cloud(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin, double max_range);

  /// Throws what insert_cloud would throw for this cloud without inserting it: std::invalid_argument for bad
  /// points, origin or max_range, or when the voxels it can touch (at most the keys its rays step through, at
  /// most its key box) with their tree nodes would exceed the memory budget.
  void check_insert(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin, double max_range) const;

  /// The same update through OctoMap's own OcTree::insertPointCloud (the reference of insert_cloud).
  void insert_cloud_octomap(const double* xyz, std::size_t n, const Eigen::Vector3d& sensor_origin, double max_range);

  /// Inserts one ray (free up to the end, occupied at the end). The origin and a reached end must lie in the
  /// key range (as for insert_cloud); max_range NaN is an error.
  void insert_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& end, double max_range);

  /// Occupancy probability of the voxel containing each point (n points, xyz); NaN where unknown.
  std::vector<double> occupancy(const double* xyz, std::size_t n) const;

  /// Centres of the occupied leaves, expanded to the finest resolution (n x 3, row-major).
  std::vector<double> occupied_centers() const;
  /// Centres (finest resolution) of the free leaves (n x 3, row-major).
  std::vector<double> free_centers() const;

  /// Axis-aligned bounds of the known space: (min, max); zeros for an empty map.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> bounds() const;

  double resolution() const;                  ///< leaf size in metres
  std::size_t size() const;                   ///< number of nodes of the tree
  std::size_t num_leaves() const;             ///< number of leaf nodes
  double occupancy_threshold() const;         ///< probability above which a voxel counts as occupied
  OctoMapConfig config() const;               ///< the sensor model in use

  /// Writes a binary `.bt` file (OcTree::writeBinary, octovis-compatible; pruned). Throws
  /// std::runtime_error naming the path on failure.
  void write(const std::string& path);
  /// Replaces this map's tree by the contents of a `.bt` file, keeping this map's sensor model.
  /// Throws std::runtime_error on failure.
  void read(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace holoscene::grid
