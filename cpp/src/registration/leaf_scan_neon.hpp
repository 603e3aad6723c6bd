#pragma once
// Internal: the NEON (aarch64) leaf scan of KdTree2D::nearest, two points per step. The squared distance
// is the scalar one's (dx * dx + dy * dy: two products, one sum, no fused multiply-add), and candidates
// are taken in the same order with the same strict '<', so the nearest point and its distance are
// bit-identical to the scalar scan; most pairs are dismissed by one vector minimum and one compare.
#include <cstdint>

#include "../core/neon.hpp"

#if HOLOSCENE_NEON
namespace holoscene::registration::detail {

/// Points [begin, end) of the tree order, p = their coordinates (x y interleaved).
inline void scan_leaf_neon(const double* p, std::uint32_t begin, std::uint32_t end, double qx, double qy,
                           double& best_d2, std::int64_t& best) {
  const float64x2_t vqx = vdupq_n_f64(qx), vqy = vdupq_n_f64(qy);
  std::uint32_t i = begin;
  for (; i + 2 <= end; i += 2, p += 4) {
    const float64x2x2_t xy = vld2q_f64(p);  // (x_i, x_i+1), (y_i, y_i+1)
    const float64x2_t dx = vsubq_f64(xy.val[0], vqx), dy = vsubq_f64(xy.val[1], vqy);
    const float64x2_t d2 = vaddq_f64(vmulq_f64(dx, dx), vmulq_f64(dy, dy));
    if (!(vminvq_f64(d2) < best_d2)) continue;
    const double a = vgetq_lane_f64(d2, 0), b = vgetq_lane_f64(d2, 1);
    if (a < best_d2) best_d2 = a, best = i;
    if (b < best_d2) best_d2 = b, best = i + 1;
  }
  if (i < end) {
    const double dx = p[0] - qx, dy = p[1] - qy;
    const double d2 = dx * dx + dy * dy;
    if (d2 < best_d2) best_d2 = d2, best = i;
  }
}

}  // namespace holoscene::registration::detail
#endif
