#pragma once
// Internal: the NEON kernels of SGM (aarch64). Census and path aggregation are left to GCC's vectoriser
// (their loops run over contiguous bytes; docs/embedded.md shows the vectorisation report); the Hamming
// cost needs a per-byte popcount (CNT), which GCC does not vectorise from __builtin_popcountll.
#include <cstddef>
#include <cstdint>

#include "../core/neon.hpp"

#if HOLOSCENE_NEON
namespace holoscene::stereo::detail {

// popcount of 8 words r[0..7] ^ c, one byte each (counts <= 64 fit): CNT gives 8 byte counts per word,
// three rounds of pairwise byte adds (ADDP) sum them, keeping the words in order.
inline uint8x16_t popcount8_xor(const uint64_t* r, uint64x2_t c) {
  const uint8x16_t a = vcntq_u8(vreinterpretq_u8_u64(veorq_u64(vld1q_u64(r), c)));
  const uint8x16_t b = vcntq_u8(vreinterpretq_u8_u64(veorq_u64(vld1q_u64(r + 2), c)));
  const uint8x16_t d = vcntq_u8(vreinterpretq_u8_u64(veorq_u64(vld1q_u64(r + 4), c)));
  const uint8x16_t e = vcntq_u8(vreinterpretq_u8_u64(veorq_u64(vld1q_u64(r + 6), c)));
  return vpaddq_u8(vpaddq_u8(a, b), vpaddq_u8(d, e));  // 2 bytes per word, words 0..7
}

/// Hamming costs of one row, as hamming_row: cost[x * D + k] = popcount(cl[x] ^ rev[W - 1 - x + k]).
inline void hamming_row_neon(const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost) {
  for (int x = 0; x < width; ++x) {
    const uint64_t cx = cl[x];
    const uint64x2_t c = vdupq_n_u64(cx);
    const uint64_t* r = rev + (width - 1 - x);
    uint8_t* o = cost + std::size_t(x) * ndisp;
    int k = 0;
    for (; k + 16 <= ndisp; k += 16)
      vst1q_u8(o + k, vpaddq_u8(popcount8_xor(r + k, c), popcount8_xor(r + k + 8, c)));
    for (; k + 8 <= ndisp; k += 8) {
      const uint8x16_t p = popcount8_xor(r + k, c);
      vst1_u8(o + k, vget_low_u8(vpaddq_u8(p, p)));
    }
    for (; k < ndisp; ++k) o[k] = uint8_t(__builtin_popcountll(cx ^ r[k]));
  }
}

}  // namespace holoscene::stereo::detail
#endif
