// Per-pixel kernels of the v-disparity ground fit (public API in holoscene/stereo/ground.hpp). The arithmetic
// follows holoscene/stereo/ground.py operation by operation (float32 where numpy works in float32, no FMA:
// -ffp-contract=off), so the results equal the numpy reference exactly.
#include "holoscene/stereo/ground.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>


namespace holoscene::stereo {

float max_finite(const float* disp, int height, int width) {
  float m = -std::numeric_limits<float>::infinity();
  const std::size_t n = std::size_t(height) * width;
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(disp[i]) && disp[i] > m) m = disp[i];
  return m;
}

void v_disparity_sums(const float* disp, int height, int width, int bins, const SlopeFilter& f, int64_t* counts,
                      double* sums) {
  const float two_k = float(2 * f.k);
  // serial: ~1 ms per 640x480 map, less than waking a thread team costs on a loaded machine
  for (int v = 0; v < height; ++v) {
    int64_t* c = counts + std::size_t(v) * bins;
    double* s = sums + std::size_t(v) * bins;
    std::fill(c, c + bins, int64_t(0));
    std::fill(s, s + bins, 0.0);
    const float* row = disp + std::size_t(v) * width;
    const float *lo = nullptr, *hi = nullptr;
    if (f.k > 0) {
      const int a = std::clamp(v - f.k, 0, height - 1 - 2 * f.k);
      lo = disp + std::size_t(a) * width;
      hi = disp + std::size_t(a + 2 * f.k) * width;
    }
    for (int u = 0; u < width; ++u) {
      const float d = row[u];
      if (!std::isfinite(d)) continue;
      if (lo) {
        const float g = (hi[u] - lo[u]) / two_k;
        if (!(std::abs(g - f.slope) < f.half_slope)) continue;  // NaN neighbours fail too, as in numpy
      }
      const float b = std::nearbyint(d);  // round half to even, as np.rint
      if (!(b >= 0.0f) || !(b < float(bins))) continue;
      const int i = int(b);
      ++c[i];
      s[i] += double(d);
    }
  }
}

int best_ground_line(const int64_t* counts, int height, int bins, const double* slopes, const double* intercepts,
                     int n, const LineScoring& p) {
  // prefix sums over the disparity axis: all pixels, and strong cells
  const std::size_t stride = std::size_t(bins) + 1;
  std::vector<int64_t> cum(std::size_t(height) * stride, 0), strong(std::size_t(height) * stride, 0);
  for (int v = 0; v < height; ++v) {
    const int64_t* c = counts + std::size_t(v) * bins;
    int64_t* cu = cum.data() + v * stride;
    int64_t* st = strong.data() + v * stride;
    for (int b = 0; b < bins; ++b) {
      cu[b + 1] = cu[b] + c[b];
      st[b + 1] = st[b] + (c[b] >= p.min_cell ? 1 : 0);
    }
  }
  const double top = double(bins - 1);
  int best = -1;
  double best_score = 0.0;
  for (int j = 0; j < n; ++j) {
    const double slope = slopes[j], intercept = intercepts[j];
    if (!(p.min_slope <= slope && slope <= p.max_slope)) continue;
    int64_t support = 0, violation = 0, n_strong = 0;
    int first = -1, last = -1;
    for (int v = 0; v < height; ++v) {
      const double pred = slope * double(v) + intercept;
      if (!(pred >= 0 && pred <= top)) continue;
      const auto lo = std::size_t(std::clamp(std::ceil(pred - p.band - 0.5), 0.0, double(bins)));
      const auto hi = std::size_t(std::clamp(std::floor(pred + p.band + 0.5) + 1, 0.0, double(bins)));
      const int64_t* cu = cum.data() + v * stride;
      const int64_t* st = strong.data() + v * stride;
      support += cu[hi] - cu[lo];
      violation += cu[lo];
      if (st[hi] > st[lo]) {
        if (first < 0) first = v;
        last = v;
        ++n_strong;
      }
    }
    if (n_strong < p.min_support_rows) continue;
    if (slope * double(last - first) < p.min_span) continue;
    const double score = double(support) - p.violation_weight * double(violation);
    if (best < 0 || score > best_score) {
      best = j;
      best_score = score;
    }
  }
  return best;
}

InlierCount count_ground_inliers(const float* disp, int height, int width, double slope, double intercept,
                                 double horizon, double band) {
  InlierCount out;
  for (int v = 0; v < height; ++v) {
    if (!(double(v) >= horizon)) continue;
    const double pred = slope * double(v) + intercept;
    const float* row = disp + std::size_t(v) * width;
    for (int u = 0; u < width; ++u) {
      if (!std::isfinite(row[u])) continue;
      ++out.below;
      if (std::abs(double(row[u]) - pred) <= band) ++out.inliers;
    }
  }
  return out;
}

void label_ground_pixels(const float* disp, int height, int width, double slope, double intercept, double horizon,
                         double tolerance, uint8_t* labels) {
  for (int v = 0; v < height; ++v) {
    const double expected = slope * double(v) + intercept;
    const bool above = double(v) < horizon;
    const float* row = disp + std::size_t(v) * width;
    uint8_t* out = labels + std::size_t(v) * width;
    for (int u = 0; u < width; ++u) {
      uint8_t l = 0;
      if (std::isfinite(row[u])) {
        const double diff = double(row[u]) - expected;
        if (above || diff > tolerance) l = 2;
        else if (std::abs(diff) <= tolerance) l = 1;
      }
      out[u] = l;
    }
  }
}

}  // namespace holoscene::stereo
