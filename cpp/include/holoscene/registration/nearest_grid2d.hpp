#pragma once
/// @file nearest_grid2d.hpp
/// Exact bounded nearest-neighbour search over a uniform 2D grid (ICP correspondences).
///
/// ICP asks for the nearest target point within a bound that is small after the first iteration (the distance to
/// the previous match, at most the correspondence gate). Every point closer than the bound lies in the few cells
/// the bound's square overlaps, so a grid whose cells hold a handful of points answers with one or two cell scans
/// and no tree descent: the same point as KdTree2D::nearest (up to exact distance ties), about 2-3x faster on
/// laser scans. Points are stored cell by cell (CSR), so a cell's points are contiguous in memory.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace holoscene::registration {

/// Static uniform grid over a copy of 2D points. Queries are const and thread-safe.
class NearestGrid2D {
 public:
  NearestGrid2D() = default;

  /// Builds the grid over `n` finite points (x0 y0 x1 y1 ...). The cell size is about three times the median
  /// spacing of consecutive input points (the beam spacing of a laser scan), grown so that the grid has at most
  /// min(4 n + 4096, 2^26) cells.
  NearestGrid2D(const double* xy, std::size_t n);

  /// Number of points.
  std::size_t size() const { return index_.size(); }
  /// Edge length of a cell (m).
  double cell_size() const { return cell_; }

  /// Nearest point to (qx, qy) with squared distance strictly below `bound_d2` (finite). Returns its input row
  /// and writes its squared distance, or returns -1 when no point is that close.
  std::int64_t nearest(double qx, double qy, double bound_d2, double* out_d2) const;

 private:
  double x0_ = 0, y0_ = 0, cell_ = 1, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_;  // cell c holds sorted points [start_[c], start_[c + 1])
  std::vector<double> sorted_;        // x y per point, cell order
  std::vector<std::uint32_t> index_;  // cell order -> input row
};

}  // namespace holoscene::registration
