#pragma once
/// @file sensor_model.hpp
/// The probabilities of an inverse range-sensor model, shared by the 2D log-odds grid (SensorModel) and the
/// 3D OctoMap (OctoMapConfig), so that both update and clamp cells the same way.

namespace holoscene::grid {

/// Hit / miss updates and clamping bounds, in probabilities. The defaults are OctoMap's own literals (clamping
/// at 0.1192 and 0.971, log-odds about -2 and +3.5), so the 2D grid agrees with OctoMap cell for cell; the
/// grid used 0.12 / 0.97 before they were unified (its maps did not change: both are far from the
/// map_server thresholds).
struct SensorProbabilities {
  double prob_hit = 0.7;     ///< occupancy probability applied to the cell of a return
  double prob_miss = 0.4;    ///< occupancy probability applied to every cell a beam crosses before its return
  double clamp_min = 0.1192; ///< lower clamping bound of a cell's probability
  double clamp_max = 0.971;  ///< upper clamping bound of a cell's probability

  /// Throws std::invalid_argument naming the field unless every value is in (0, 1), prob_hit > 0.5,
  /// prob_miss < 0.5 and clamp_min < 0.5 < clamp_max.
  void validate() const;
};

}  // namespace holoscene::grid
