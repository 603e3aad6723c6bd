#pragma once
/// @file occupancy_grid.hpp
/// 2D log-odds occupancy grid with exact (Amanatides-Woo) beam traversal and a vehicle-centred
/// rolling mode that never accumulates resampling blur.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "holoscene/grid/sensor_model.hpp"

namespace holoscene::grid {

/// Inverse sensor model of a range sensor: the shared probabilities (OctoMap's defaults) plus what only the 2D
/// grid uses.
struct SensorModel : SensorProbabilities {
  bool clear_no_return = false;   ///< beams with range >= max_range clear free space up to max_range
  double min_range = 0.0;         ///< beams shorter than this are ignored (0: keep every beam)

  /// Throws std::invalid_argument naming the field (SensorProbabilities::validate, and min_range finite >= 0).
  void validate() const;
};

/// log(p / (1 - p)).
double logit(double p);

/// One cell index: column ix (x) and row iy (y).
struct CellIndex {
  int ix;  ///< column (x direction)
  int iy;  ///< row (y direction)
};

/// Cells crossed by the segment a -> b in a grid of `width` x `height` unit cells whose lower-left
/// corner is (0, 0) (coordinates in cell units). Every cell the segment passes through with positive
/// length is listed exactly once, in order from a to b; the part of the segment outside the grid is
/// clipped away. `end_inside` is set to true when b lies inside the grid (the last cell then contains b).
void traverse_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int width, int height,
                      std::vector<CellIndex>& cells, bool* end_inside = nullptr);

/// A 2D log-odds occupancy grid. Cells are float32 log-odds, row-major (height rows, width columns);
/// row 0 is at the origin's y, column 0 at the origin's x. Unobserved cells hold 0 (p = 0.5).
///
/// Rolling mode: after the first move() the map is kept in a larger world-aligned buffer (the frame of
/// the grid at the first move) that is shifted by whole cells only; the public (vehicle-frame) grid is
/// resampled from it with nearest-neighbour lookup through the accumulated transform, so repeated
/// small moves never blur or drift the map.
class OccupancyGrid {
 public:
  /// Grid of resolution metres per cell covering width_m x height_m, lower-left corner at `origin`.
  OccupancyGrid(double resolution, double width_m, double height_m, const Eigen::Vector2d& origin,
                const SensorModel& model = SensorModel());

  double resolution() const { return resolution_; }  ///< metres per cell
  int width() const { return view_.width; }          ///< number of columns (x)
  int height() const { return view_.height; }        ///< number of rows (y)
  Eigen::Vector2d origin() const { return origin_; } ///< world position of the lower-left corner
  const SensorModel& model() const { return model_; } ///< the inverse sensor model

  /// Log-odds cells (height x width, row-major). The pointer stays valid for the grid's lifetime.
  const float* log_odds_data() const { return view_.L.data(); }
  /// 1 for cells that received at least one update (height x width, row-major); stable pointer.
  const uint8_t* observed_data() const { return view_.obs.data(); }

  /// Inserts one scan. T_world_sensor is a rigid 3x3 SE(2) matrix; beam i has range ranges[i] at angle
  /// angles[i] in the sensor frame. Free cells up to the return, occupied at the return (if range <
  /// max_range), nothing behind it. Each cell is updated at most once per scan, hits before misses.
  void insert_scan(const double* ranges, const double* angles, std::size_t n, const Eigen::Matrix3d& T_world_sensor,
                   double max_range);
  /// Same with a rigid 4x4 homogeneous pose: beams lie in the sensor's x-y plane and are projected
  /// onto the world x-y plane.
  void insert_scan(const double* ranges, const double* angles, std::size_t n, const Eigen::Matrix4d& T_world_sensor,
                   double max_range);
  /// Inserts n_scans scans of n_beams beams each (ranges row-major n_scans x n_beams; angles n_beams, or
  /// n_scans x n_beams when angles_per_scan), in order, with one rigid 3x3 pose per scan. Everything is
  /// validated before the first scan is applied.
  void insert_scans(const double* ranges, const double* angles, std::size_t n_scans, std::size_t n_beams,
                    bool angles_per_scan, const Eigen::Matrix3d* T_world_sensor, double max_range);
  /// Hit-only update of the cells containing the given world points (x, y interleaved, n points);
  /// each cell once.
  void insert_points(const double* xy, std::size_t n);

  /// Adds a log-odds increment per cell (height x width), with clamping; non-finite or zero entries
  /// are skipped. Counts one update per changed cell.
  void add_log_odds(const float* delta);
  /// Replaces the cells: log-odds (no clamping) and observed flags, each height x width.
  void assign(const float* log_odds, const uint8_t* observed);

  /// Vehicle-centred rolling step: the vehicle moved so that old-frame points p map to T_new_old p.
  void move(const Eigen::Matrix3d& T_new_old);

  /// Total number of cell updates applied since construction.
  std::uint64_t update_count() const { return update_count_; }

  /// Clears every cell (log-odds 0, unobserved); geometry and rolling state are kept.
  void clear();

  /// Scans whose beams cross at least this many cells (estimated) are inserted on several threads
  /// (holoscene::set_num_threads), in bands cut at the sensor; the result is bit-identical to the
  /// serial insertion. Default 1,000,000.
  void set_parallel_min_cells(std::uint64_t cells);

  /// Testing hook: resamples the whole rolling-mode grid from its world-aligned buffer (insertions
  /// only update the grid cells they changed; the result must be the same).
  void resample_view_for_testing() {
    if (rolling_) refresh_view();
  }

  /// Testing hook: whether inserting may use the AVX2 kernel (on CPUs that have it; default true). The
  /// SSE2, AVX2 and portable kernels must give bit-identical grids. Process-wide.
  static void allow_avx2_for_testing(bool allow);

 private:
  struct Buffer {
    int width = 0, height = 0;
    Eigen::Vector2d origin{0, 0};  // lower-left corner in the buffer's frame
    std::vector<float> L;
    std::vector<uint8_t> obs;
    // Per-scan scratch, all zero between calls: the update a cell gets in this scan (kFree or kHit),
    // and one dirty flag per 64-cell chunk of `mark` so that applying the marks skips untouched memory.
    std::vector<uint8_t> mark;
    std::vector<uint8_t> dirty;
    void allocate(int w, int h);
    void set_mark(std::size_t idx, uint8_t value);  // mark[idx] = value, and flag its chunk dirty
  };

  static void validate_beams(const double* ranges, const double* angles, std::size_t n, double max_range,
                             const std::string& where);
  void insert_affine(const double* ranges, const double* angles, std::size_t n, const Eigen::Matrix2d& A,
                     const Eigen::Vector2d& t, double max_range);
  Buffer& target() { return rolling_ ? anchor_ : view_; }
  std::uint64_t apply_marks(Buffer& B, std::vector<std::size_t>* changed = nullptr);
  void apply_scan_marks(Buffer& B);  // apply_marks, counted, and (rolling mode) the grid cells refreshed
  void clear_marks(Buffer& B);
  // Rolling mode: how grid (view) cells map to anchor cells under the current transform.
  struct ViewMap {
    Eigen::Vector2d c00, step_x, step_y;  // anchor cell coordinates of grid cell centre (ix, iy): c00 + ix sx + iy sy
  };
  ViewMap view_map() const;
  std::int64_t anchor_index(const ViewMap& m, int ix, int iy) const;
  void refresh_view();        // resamples every grid cell from the anchor
  void refresh_view_cells(const std::vector<std::size_t>& changed);  // only the grid cells showing these anchor cells
  void recentre_anchor();

  double resolution_;
  Eigen::Vector2d origin_;
  SensorModel model_;
  float l_hit_, l_miss_, l_min_, l_max_;
  Buffer view_;    // the public grid (its memory is never reallocated)
  Buffer anchor_;  // world-aligned buffer used once rolling
  bool rolling_ = false;
  Eigen::Matrix3d T_anchor_grid_ = Eigen::Matrix3d::Identity();
  std::uint64_t update_count_ = 0;
  std::uint64_t parallel_min_cells_ = 1000000;
  std::vector<double> ends_;  // per-scan scratch: beam end points
  std::vector<std::size_t> changed_;  // rolling mode: anchor cells changed by an insertion (scratch)
  std::vector<uint8_t> band_dirty_;  // dirty flags of the second band when inserting on two threads
  std::vector<double> cached_angles_, cached_cos_sin_;  // cos/sin of the last scan's beam angles
};

/// Throws std::invalid_argument unless T is a rigid 3x3 SE(2) matrix (orthonormal rotation, det +1,
/// last row 0 0 1); `name` is used in the message.
void require_rigid(const Eigen::Matrix3d& T, const char* name);
/// Same for a 4x4 homogeneous SE(3) matrix.
void require_rigid(const Eigen::Matrix4d& T, const char* name);

}  // namespace holoscene::grid
