#pragma once
/// @file stereo_grid.hpp
/// The stereo inverse sensor model's per-pixel pass (holoscene.grid.stereo_grid): back-projection of the
/// labelled disparity pixels, road cells, and the Gaussian spread of each obstacle measurement along its
/// viewing ray. Arithmetic as in the numpy reference (holoscene/grid/stereo_reference.py), without FMA.

#include <cstdint>

namespace holoscene::grid {

/// Rectified stereo camera on the vehicle (x forward, y left, z up) and the sensor model's parameters.
struct StereoGridParams {
  double focal = 0, baseline = 0, cx = 0, cy = 0;  ///< px, m, px, px
  double height = 0, pitch = 0;                    ///< camera height above the road (m), pitch (rad, down > 0)
  double max_range = 40, x_offset = 0;             ///< usable depth (m), camera x in the vehicle frame (m)
  double sigma_disparity = 0.5, min_disparity = 0.5, n_sigma = 3, max_obstacle_height = 3;
};

/// Grid geometry: cell (ix, iy) covers [ox + ix res, ox + (ix + 1) res) x [oy + iy res, ...), row-major (iy, ix).
struct GridGeometry {
  double resolution = 0.1, ox = 0, oy = 0;
  int width = 0, height = 0;
};

/// One frame's cell masses: occ_w[i] = the largest Gaussian mass of an obstacle measurement (the pixels of
/// one cell and grouped, their mean point and depth) in cell i, road[i] = 1 where a road pixel fell.
/// disp: height x width float32 (NaN invalid), labels: 0 unknown, 1 road, 2 obstacle; occ_w and road have
/// geometry.width * geometry.height entries.
void stereo_grid_masses(const float* disp, const uint8_t* labels, int height, int width, const StereoGridParams& p,
                        const GridGeometry& g, double* occ_w, uint8_t* road);

}  // namespace holoscene::grid
