#pragma once
/// @file icp2d.hpp
/// 2D ICP scan matching: point-to-point (closed form) and point-to-line (Gauss-Newton), kd-tree
/// correspondences, distance gating + trimming, and convergence flags that can be trusted.

#include <Eigen/Core>

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "holoscene/registration/kdtree2d.hpp"
#include "holoscene/registration/nearest_grid2d.hpp"

namespace holoscene::registration {

/// ICP error metric.
enum class ICPMethod {
  PointToPoint,  ///< minimise |R p + t - q|^2, closed-form (2D Umeyama/SVD) per iteration
  PointToLine,   ///< minimise (n_q . (R p + t - q))^2, Gauss-Newton; n_q from PCA of the target's neighbours
};

/// ICP settings. Defaults suit indoor laser scans in metres.
struct ICP2DConfig {
  ICPMethod method = ICPMethod::PointToLine;  ///< error metric
  double max_correspondence_distance = 0.5;   ///< pairs farther apart than this (m) are rejected
  double trim_fraction = 0.9;                 ///< keep this fraction (0, 1] of the closest gated pairs
  int max_iterations = 50;                    ///< iteration cap (>= 1)
  double tolerance_translation = 1e-4;        ///< converged when the update's translation (m) ...
  double tolerance_rotation = 1e-4;           ///< ... and rotation (rad) fall below these
  double min_inlier_ratio = 0.3;              ///< converged needs num_inliers / num_source >= this
  int min_inliers = 10;                       ///< converged needs at least this many inliers
  double max_rmse = -1.0;                     ///< converged needs rmse <= this; < 0: 0.4 * max_correspondence_distance
  double min_degeneracy = 1e-2;               ///< point-to-line: converged needs the normalised Hessian's
                                              ///< smallest/largest eigenvalue ratio >= this (0 disables)

  /// Throws std::invalid_argument naming the first field out of its range (the one owner of these rules).
  void validate() const;
};

/// Outcome of one ICP run.
struct ICP2DResult {
  Eigen::Matrix3d T_target_source = Eigen::Matrix3d::Identity();  ///< SE(2) pose of the source in the target frame
  int iterations = 0;          ///< iterations performed
  double inlier_ratio = 0.0;   ///< num_inliers / number of source points
  double rmse = 0.0;           ///< RMS residual of the inliers at the final pose (metric of the method), m
  bool converged = false;      ///< update < tolerance AND enough inliers AND rmse <= max_rmse AND (point-to-line) not degenerate
  int num_inliers = 0;         ///< gated + trimmed correspondences at the final pose
  double degeneracy = 0.0;     ///< smallest/largest eigenvalue ratio of the normalised Hessian (1 = well constrained)
  std::string status;          ///< "converged" or why not
};

/// A prepared ICP target: kd-tree (normals), a uniform grid (correspondences) and (optionally) PCA normals, built
/// once and reused for many sources.
class ICP2DTarget {
 public:
  /// Builds the target over `n` points (x0 y0 x1 y1 ...). `normal_neighbors` > 0 also estimates a normal per
  /// point from its k nearest neighbours (needed by point-to-line); 0 skips normals.
  /// Throws std::invalid_argument on non-finite points or normal_neighbors not in {0} U [3, 64].
  ICP2DTarget(const double* xy, std::size_t n, int normal_neighbors = 8);

  /// Number of target points.
  std::size_t size() const { return points_.size() / 2; }
  /// Target point i.
  Eigen::Vector2d point(std::size_t i) const { return Eigen::Vector2d(points_[2 * i], points_[2 * i + 1]); }
  /// The points, x y per row in input order.
  const double* data() const { return points_.data(); }
  /// True if normals were estimated.
  bool has_normals() const { return !normals_.empty(); }
  /// The kd-tree over the target points. Built on first use (the normals need it only where neighbour distances
  /// tie; ICP searches the grid), thread-safe.
  const KdTree2D& tree() const;
  /// The grid that answers ICP's bounded nearest-neighbour queries.
  const NearestGrid2D& grid() const { return grid_; }
  /// Unit normal of point i (undefined if !has_normals()).
  Eigen::Vector2d normal(std::size_t i) const { return Eigen::Vector2d(normals_[2 * i], normals_[2 * i + 1]); }
  /// Whether point i got a usable normal (its neighbours lie close to a line).
  bool normal_valid(std::size_t i) const { return normal_ok_[i] != 0; }
  /// Per point, a lower bound of its squared distance to every point but its neighbouring rows (OrderedNearest2D's
  /// clearance cache), found with the normals' neighbours; empty without normals.
  const std::vector<double>& clearance() const { return clearance_; }
  /// Normals as (N, 2) row-major (empty if not estimated).
  const std::vector<double>& normals() const { return normals_; }

 private:
  /// The k nearest points of point i (itself included), as KdTree2D::knn returns them; the grid search starts
  /// at squared radius `start_d2` (<= 0: one cell).
  int knn_for_normal(int i, int k, double start_d2, std::int64_t* idx, double* d2) const;

  struct LazyTree {
    std::once_flag once;
    std::unique_ptr<KdTree2D> tree;
  };
  std::vector<double> points_;
  std::shared_ptr<LazyTree> tree_ = std::make_shared<LazyTree>();  // shared by copies (same points)
  NearestGrid2D grid_;
  std::vector<double> normals_;
  std::vector<unsigned char> normal_ok_;
  std::vector<double> clearance_;
};

/// Registers `source` (n points, x0 y0 ...) onto a prepared target, starting from T_init (3x3 SE(2)).
/// Throws std::invalid_argument for invalid settings, non-finite points, a non-rigid T_init, or point-to-line
/// on a target without normals. Hopeless inputs return converged = false with a status, never a fake success.
ICP2DResult icp2d(const double* source_xy, std::size_t n, const ICP2DTarget& target, const Eigen::Matrix3d& T_init,
                  const ICP2DConfig& config);

/// Convenience overload building the target (normals only for point-to-line).
ICP2DResult icp2d(const std::vector<Eigen::Vector2d>& source, const std::vector<Eigen::Vector2d>& target,
                  const Eigen::Matrix3d& T_init, const ICP2DConfig& config);

/// Throws std::invalid_argument naming `name` unless T is a 3x3 rigid SE(2) matrix (orthonormal rotation,
/// det +1, last row 0 0 1, finite) within `tol`.
void check_se2(const Eigen::Matrix3d& T, const char* name, double tol = 1e-6);

/// SE(2) matrix from (x, y, theta).
Eigen::Matrix3d se2(double x, double y, double theta);

}  // namespace holoscene::registration
