#pragma once
// Internal: the NEON (aarch64) variant of OccupancyGrid::apply_marks' 16-cell step, the twin of its SSE2
// step: the same float operations per cell (one add, then a min for a hit or a max for a free cell), so
// the log-odds are bit-identical to the scalar and the SSE2 paths.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../core/neon.hpp"
#include "segment_traversal.hpp"

#if HOLOSCENE_NEON
namespace holoscene::grid::detail {

struct MarkUpdateNeon {
  float32x4_t lh, lmax, lm, lmin;
  MarkUpdateNeon(float l_hit, float l_max, float l_miss, float l_min)
      : lh(vdupq_n_f32(l_hit)), lmax(vdupq_n_f32(l_max)), lm(vdupq_n_f32(l_miss)), lmin(vdupq_n_f32(l_min)) {}

  /// Cells [bb, bb + 16): applies and clears their marks, sets their observed flags; returns how many
  /// were marked and appends their indices to `changed` (if not null) in memory order.
  inline unsigned step16(float* L, std::uint8_t* O, std::uint8_t* M, std::size_t bb,
                         std::vector<std::size_t>* changed) const {
    const uint8x16_t m = vld1q_u8(M + bb);
    if (vmaxvq_u8(m) == 0) return 0;
    const uint8x16_t marked = vminq_u8(m, vdupq_n_u8(1));  // 1 where the cell has a mark
    if (changed)
      for (int j = 0; j < 16; ++j)
        if (M[bb + j]) changed->push_back(bb + j);
    vst1q_u8(O + bb, vorrq_u8(vld1q_u8(O + bb), marked));
    vst1q_u8(M + bb, vdupq_n_u8(0));
    const uint16x8_t lo = vmovl_u8(vget_low_u8(m)), hi = vmovl_u8(vget_high_u8(m));
    const uint32x4_t q[4] = {vmovl_u16(vget_low_u16(lo)), vmovl_u16(vget_high_u16(lo)), vmovl_u16(vget_low_u16(hi)),
                             vmovl_u16(vget_high_u16(hi))};
    for (int k = 0; k < 4; ++k) {
      float* p = L + bb + 4 * k;
      const float32x4_t l = vld1q_f32(p);
      const uint32x4_t is_hit = vceqq_u32(q[k], vdupq_n_u32(kHit));
      const uint32x4_t is_free = vceqq_u32(q[k], vdupq_n_u32(kFree));
      const float32x4_t l_hit = vminq_f32(vaddq_f32(l, lh), lmax);
      const float32x4_t l_free = vmaxq_f32(vaddq_f32(l, lm), lmin);
      vst1q_f32(p, vbslq_f32(is_hit, l_hit, vbslq_f32(is_free, l_free, l)));
    }
    return vaddlvq_u8(marked);
  }
};

}  // namespace holoscene::grid::detail
#endif
