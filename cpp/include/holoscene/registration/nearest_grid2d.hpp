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

  /// Smallest squared distance from (qx, qy) to a point whose input row lies outside [lo, hi], or `bound_d2` when
  /// none is strictly closer than that (a lower bound then). ICP's clearance of a target point from all but its
  /// neighbouring rows.
  double min_d2_outside(double qx, double qy, double bound_d2, std::uint32_t lo, std::uint32_t hi) const;

  /// The (at most) `k` nearest points to (qx, qy) with squared distance <= `bound_d2`, ascending (equal distances
  /// in cell order): writes their input rows and squared distances, returns how many.
  int nearest_k(double qx, double qy, double bound_d2, int k, std::int64_t* out_index, double* out_d2) const;

 private:
  /// Cell index box overlapped by the square of half-side sqrt(bound_d2) around (qx, qy); false if empty.
  bool cell_range(double qx, double qy, double bound_d2, int* ix0, int* ix1, int* iy0, int* iy1) const;

  double x0_ = 0, y0_ = 0, cell_ = 1, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_;  // cell c holds sorted points [start_[c], start_[c + 1])
  std::vector<double> sorted_;        // x y per point, cell order
  std::vector<std::uint32_t> index_;  // cell order -> input row
};

/// Exact nearest-neighbour search that starts from a guessed row of points stored in scan order (a laser scan, or
/// keyframes of scans): neighbouring beams hit neighbouring rows, so the previous ICP match of a point, or the match
/// of the previous source point, is next to the answer. The start walks along the rows while a neighbouring row is
/// closer. If the end row c is strictly closer than rows c +- 1 and the query lies within half of c's clearance
/// (its distance to every row but c - 1, c, c + 1), c is the unique nearest point by the triangle inequality and
/// the grid is not searched; otherwise the grid searches with a bound that just includes c. The answer is always
/// what NearestGrid2D::nearest returns with the warm-start bound (ties included): any ordering of the rows is
/// correct, a scan order is only faster. One instance per thread (it caches clearances).
class OrderedNearest2D {
 public:
  /// `xy` (n rows, the points `grid` was built on) must outlive the search; so must `clearance`, a cache of lower
  /// bounds of the n squared clearances (-1: not computed), (re)sized here; valid for any search on the same points.
  OrderedNearest2D(const double* xy, std::size_t n, const NearestGrid2D& grid, double max_d2,
                   std::vector<double>* clearance);

  /// Nearest row to (qx, qy) with squared distance below max_d2, or -1, searched from row `start` (-1: none).
  /// `prev` is the previous match (-1: none); when nothing is strictly closer than it (and it is within max_d2)
  /// it is returned, as NearestGrid2D::nearest with the bound min(max_d2, d2(prev)) would decide.
  std::int64_t nearest(double qx, double qy, std::int64_t start, std::int64_t prev, double* out_d2);

  /// ICP's pass over `n` queries (x y rows, in scan order): nearest() of each query started from its previous match
  /// `nn[i]` (-1: none; then from the match of query i - 1). Writes the match to nn[i] and its squared distance to
  /// nn_d2[i]; a query without a match keeps its previous match in nn[i] (the next pass's warm start) and gets
  /// nn_d2[i] = inf.
  void update(const double* q, std::size_t n, std::int64_t* nn, double* nn_d2);

 private:
  /// Squared distance of row c to every row but c - 1, c, c + 1 (capped; cached).
  double clearance2(std::int64_t c);

  const double* xy_;
  std::int64_t n_;
  const NearestGrid2D& grid_;
  double max_d2_;
  std::vector<double>& clearance_;
};

}  // namespace holoscene::registration
