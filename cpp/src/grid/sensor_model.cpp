// The shared sensor-model rules (SensorProbabilities::validate), used by the 2D grid and OctoMap.
#include "holoscene/grid/sensor_model.hpp"

#include <stdexcept>
#include <string>

#include "../core/format.hpp"

namespace holoscene::grid {

using holoscene::detail::format_number;

void SensorProbabilities::validate() const {
  const auto require_prob = [](double p, const char* name) {
    if (!(p > 0 && p < 1)) throw std::invalid_argument(std::string(name) + " must be in (0, 1), got " + format_number(p));
  };
  require_prob(prob_hit, "prob_hit");
  require_prob(prob_miss, "prob_miss");
  require_prob(clamp_min, "clamp_min");
  require_prob(clamp_max, "clamp_max");
  if (!(prob_hit > 0.5)) throw std::invalid_argument("prob_hit must be > 0.5, got " + format_number(prob_hit));
  if (!(prob_miss < 0.5)) throw std::invalid_argument("prob_miss must be < 0.5, got " + format_number(prob_miss));
  if (!(clamp_min < 0.5 && clamp_max > 0.5))
    throw std::invalid_argument("clamp_min must be < 0.5 < clamp_max, got clamp_min=" + format_number(clamp_min) +
                                " clamp_max=" + format_number(clamp_max));
}

}  // namespace holoscene::grid
