#pragma once
/// @file kdtree2d.hpp
/// A small static 2D kd-tree for nearest-neighbour and k-nearest queries (ICP correspondences, normals).

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace holoscene::registration {

/// Static 2D kd-tree over a copy of the points. Built once (O(N log N)), then queried many times;
/// queries are const and thread-safe. Indices returned are rows of the original input.
class KdTree2D {
 public:
  /// Builds the tree over `n` points stored row-major as x0 y0 x1 y1 ...
  /// Throws std::invalid_argument if a coordinate is not finite or leaf_size < 1.
  KdTree2D(const double* xy, std::size_t n, int leaf_size = 8);

  /// Builds the tree over a vector of points.
  explicit KdTree2D(const std::vector<Eigen::Vector2d>& points, int leaf_size = 8);

  /// Number of points in the tree.
  std::size_t size() const { return index_.size(); }

  /// Point with original row `i` (0 <= i < size()).
  Eigen::Vector2d point(std::size_t i) const { return Eigen::Vector2d(original_[2 * i], original_[2 * i + 1]); }

  /// Nearest point to `q` whose squared distance is below `max_distance_sq`.
  /// Returns its original row, or -1 if there is none; `out_distance_sq` receives its squared distance.
  std::int64_t nearest(const Eigen::Vector2d& q, double* out_distance_sq,
                       double max_distance_sq = std::numeric_limits<double>::infinity()) const;

  /// Up to `k` nearest points to `q` within `max_distance_sq`, sorted by distance. Writes original rows into
  /// `out_index` and squared distances into `out_distance_sq` (both of capacity k); returns how many were found.
  int knn(const Eigen::Vector2d& q, int k, std::int64_t* out_index, double* out_distance_sq,
          double max_distance_sq = std::numeric_limits<double>::infinity()) const;

 private:
  struct Node {
    std::uint32_t begin, end;  // range in sorted_ (leaf) or children (inner)
    std::int32_t left, right;  // -1 for leaves
    int dim;
    double split;
  };
  void build(const double* xy, std::size_t n, int leaf_size);
  std::int32_t build_node(std::uint32_t begin, std::uint32_t end, int leaf_size);

  std::vector<double> original_;        // input order, 2 per point
  std::vector<double> sorted_;          // tree order, 2 per point
  std::vector<std::uint32_t> index_;    // tree order -> original row
  std::vector<Node> nodes_;
};

}  // namespace holoscene::registration
