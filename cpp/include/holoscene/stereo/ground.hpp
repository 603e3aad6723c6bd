#pragma once
/// @file ground.hpp
/// Per-pixel kernels of the v-disparity ground fit (holoscene.stereo.ground keeps the line search and the
/// refit; these are its passes over the disparity map and the candidate scoring, with numpy's arithmetic:
/// every result equals the numpy reference bit for bit).

#include <cstdint>

namespace holoscene::stereo {

/// Keeps only pixels whose disparity changes along the column like a road of slope `slope`:
/// g = (d[a + 2k] - d[a]) / (2k) in float, a = clamp(v - k, 0, H - 1 - 2k), kept when |g - slope| < half_slope.
struct SlopeFilter {
  int k = 0;               ///< row offset, 1 <= k <= (H - 1) / 2; 0 = no filter
  float slope = 0.0f;
  float half_slope = 0.0f;
};

/// Largest finite disparity of the map, -inf when none is finite.
float max_finite(const float* disp, int height, int width);

/// v-disparity histogram: counts[v * bins + b] = pixels of row v whose disparity rounds (to even) to b, and
/// sums[...] = the sum (double, row-major order) of their disparities. NaN/inf pixels, bins outside [0, bins)
/// and pixels the filter rejects are left out.
void v_disparity_sums(const float* disp, int height, int width, int bins, const SlopeFilter& filter,
                      int64_t* counts, double* sums);

/// Scoring of Hough candidates d = slope * v + intercept on the v-disparity counts (see estimate_ground).
struct LineScoring {
  int64_t min_cell = 3;         ///< a cell with at least this many pixels is strong
  double band = 2.0;            ///< half-width (px) of the supporting band
  double violation_weight = 2.0;
  double min_slope = 1e-3, max_slope = 10.0;
  int min_support_rows = 10;    ///< rows with a strong cell in the band
  double min_span = 4.0;        ///< disparity span of the strong rows
};

/// Index of the best candidate (support - violation_weight * violation, the first of equal scores), -1 if
/// none passes the slope, support-row and span tests.
int best_ground_line(const int64_t* counts, int height, int bins, const double* slopes, const double* intercepts,
                     int n, const LineScoring& p);

/// Valid pixels at or below the horizon row, and those within `band` of the line: (below, inliers).
struct InlierCount {
  int64_t below = 0, inliers = 0;
};
InlierCount count_ground_inliers(const float* disp, int height, int width, double slope, double intercept,
                                 double horizon, double band);

/// Pixel labels of GroundEstimate.label_pixels: 0 unknown/invalid, 1 road, 2 obstacle.
void label_ground_pixels(const float* disp, int height, int width, double slope, double intercept, double horizon,
                         double tolerance, uint8_t* labels);

}  // namespace holoscene::stereo
