#pragma once
// Internal: OccupancyGrid::apply_marks on AVX2 CPUs (chosen at run time; the library's baseline is SSE2): the
// dirty flags tested 32 at a time, a 64-cell chunk as two 32-byte mark vectors and eight 8-float steps. The
// same float operations per cell as the scalar, SSE2 and NEON paths (one add, then a min for a hit or a max
// for a free cell), so the log-odds are bit-identical to theirs.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "segment_traversal.hpp"

#if (defined(__x86_64__) || defined(__i386__)) && !defined(HOLOSCENE_PORTABLE)
#include <immintrin.h>
#define HOLOSCENE_GRID_AVX2 1

namespace holoscene::grid::detail {

inline bool cpu_has_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2");
  return ok;
}

#define HOLOSCENE_TARGET_AVX2 __attribute__((target("avx2"), always_inline))

struct MarkUpdateAvx2 {
  float lh, lmax, lm, lmin;  // the log-odds of a hit and of a miss, and the clamping bounds
};

/// The full 64-cell chunk at cell b: applies and clears its marks, sets the observed flags; adds the marked
/// cells to `counted` (per-lane sums) and their indices to `changed` (if not null), in memory order.
HOLOSCENE_TARGET_AVX2 inline void apply_chunk_avx2(float* L, std::uint8_t* O, std::uint8_t* M, std::size_t b,
                                                   const MarkUpdateAvx2& u, __m256i& counted,
                                                   std::vector<std::size_t>* changed) {
  const __m256 vlh = _mm256_set1_ps(u.lh), vlmax = _mm256_set1_ps(u.lmax), vlm = _mm256_set1_ps(u.lm),
               vlmin = _mm256_set1_ps(u.lmin);
  const __m256i zero = _mm256_setzero_si256(), one8 = _mm256_set1_epi8(1);
  const __m256i free32 = _mm256_set1_epi32(kFree), hit32 = _mm256_set1_epi32(kHit);
  for (std::size_t bb = b; bb < b + kChunk; bb += 32) {
    const __m256i m = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(M + bb));
    if (_mm256_testz_si256(m, m)) continue;
    const __m256i marked = _mm256_min_epu8(m, one8);  // 1 where the cell has a mark
    if (changed)
      for (unsigned bits = ~unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi8(m, zero))); bits; bits &= bits - 1)
        changed->push_back(bb + unsigned(__builtin_ctz(bits)));
    counted = _mm256_add_epi64(counted, _mm256_sad_epu8(marked, zero));
    __m256i* op = reinterpret_cast<__m256i*>(O + bb);
    _mm256_storeu_si256(op, _mm256_or_si256(_mm256_loadu_si256(op), marked));
    for (int k = 0; k < 4; ++k) {
      float* p = L + bb + 8 * k;
      const __m256i q = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(M + bb + 8 * k)));
      const __m256 l = _mm256_loadu_ps(p);
      const __m256 is_hit = _mm256_castsi256_ps(_mm256_cmpeq_epi32(q, hit32));
      const __m256 is_free = _mm256_castsi256_ps(_mm256_cmpeq_epi32(q, free32));
      const __m256 l_hit = _mm256_min_ps(_mm256_add_ps(l, vlh), vlmax);
      const __m256 l_free = _mm256_max_ps(_mm256_add_ps(l, vlm), vlmin);
      _mm256_storeu_ps(p, _mm256_blendv_ps(_mm256_blendv_ps(l, l_free, is_free), l_hit, is_hit));
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(M + bb), zero);
  }
}

/// Applies and clears the marks of every dirty chunk and clears the flags (nchunk of them, the last one the
/// spare); n cells. Returns the number of updates; appends the updated cells to `changed` (if not null) in
/// memory order.
__attribute__((target("avx2"))) inline std::uint64_t apply_marks_avx2(float* L, std::uint8_t* O, std::uint8_t* M,
                                                                      std::uint8_t* D, std::size_t n, std::size_t nchunk,
                                                                      const MarkUpdateAvx2& u,
                                                                      std::vector<std::size_t>* changed) {
  __m256i counted = _mm256_setzero_si256();
  std::uint64_t count = 0;
  const std::size_t full = n >> kChunkShift;  // chunks [0, full) have 64 cells
  auto partial = [&](std::size_t c) {  // the last, partial chunk, or the spare flag (b >= n)
    for (std::size_t j = c << kChunkShift; j < n; ++j) {
      if (M[j] == kHit)
        L[j] = std::min(L[j] + u.lh, u.lmax);
      else if (M[j] == kFree)
        L[j] = std::max(L[j] + u.lm, u.lmin);
      else
        continue;
      O[j] = 1;
      M[j] = 0;
      ++count;
      if (changed) changed->push_back(j);
    }
  };
  std::size_t c = 0;
  for (; c + 32 <= nchunk; c += 32) {
    const __m256i d = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(D + c));
    unsigned bits = ~unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi8(d, _mm256_setzero_si256())));
    if (!bits) continue;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(D + c), _mm256_setzero_si256());
    for (; bits; bits &= bits - 1) {
      const std::size_t cc = c + unsigned(__builtin_ctz(bits));
      if (cc < full)
        apply_chunk_avx2(L, O, M, cc << kChunkShift, u, counted, changed);
      else
        partial(cc);
    }
  }
  for (; c < nchunk; ++c) {
    if (!D[c]) continue;
    D[c] = 0;
    if (c < full)
      apply_chunk_avx2(L, O, M, c << kChunkShift, u, counted, changed);
    else
      partial(c);
  }
  alignas(32) std::uint64_t lanes[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), counted);
  return count + lanes[0] + lanes[1] + lanes[2] + lanes[3];
}

}  // namespace holoscene::grid::detail
#endif
