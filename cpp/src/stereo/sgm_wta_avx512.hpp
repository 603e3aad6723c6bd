#pragma once
// Internal: the AVX-512 winner-take-all steps shared by wta_row_avx512 (sgm_wta.cpp) and the fused
// aggregation + WTA kernel (sgm_aggregate_avx512.cpp). x86 builds only; forced inline into AVX-512 callers.
#include <algorithm>
#include <climits>
#include <cstdint>

#include "sgm_simd.hpp"

#if HOLOSCENE_X86_KERNELS
namespace holoscene::stereo::detail {

/// Lanes 0..31 and 32..63 of the disparity index, int16.
HOLOSCENE_AVX512 HOLOSCENE_INLINE __m512i wta_iota() {
  return _mm512_set_epi16(31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 12, 11, 10, 9,
                          8, 7, 6, 5, 4, 3, 2, 1, 0);
}

/// Minimum of 32 non-negative int16 lanes (PHMINPOSUW on the last 8).
HOLOSCENE_AVX512 HOLOSCENE_INLINE int16_t hmin_epi16_512(__m512i m) {
  const __m256i h = _mm256_min_epi16(_mm512_castsi512_si256(m), _mm512_extracti64x4_epi64(m, 1));
  const __m128i g = _mm_min_epi16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
  return int16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(g)) & 0xFFFF);
}

/// One pixel's D <= 64 sums in two vectors (v0: k < 32, v1: k >= 32, lanes >= D set to SHRT_MAX; m0, m1 the
/// lanes < D): the smallest sum -> *mn and the first k that has it (0 if none), without data-dependent
/// branches (both halves compared at once).
HOLOSCENE_AVX512 HOLOSCENE_INLINE int wta_best64(__m512i v0, __m512i v1, __mmask32 m0, __mmask32 m1, int16_t* mn) {
  *mn = hmin_epi16_512(_mm512_min_epi16(v0, v1));
  const __m512i mv = _mm512_set1_epi16(*mn);
  const uint64_t eq = uint64_t(_mm512_mask_cmpeq_epi16_mask(m0, v0, mv)) |
                      (uint64_t(_mm512_mask_cmpeq_epi16_mask(m1, v1, mv)) << 32);
  return eq ? int(__builtin_ctzll(eq)) : 0;
}

/// Uniqueness test of wta_best64's result b (minimum mn > 0, uniqueness in percent, > 0): false if some sum
/// at |k - b| > 1 has S[k] * (100 - u) < mn * 100, i.e. S[k] <= thr. iota32 = iota + 32.
HOLOSCENE_AVX512 HOLOSCENE_INLINE bool wta_unique64(__m512i v0, __m512i v1, __mmask32 m0, __mmask32 m1, int16_t mn,
                                                    int b, int uniqueness, __m512i iota, __m512i iota32) {
  const int thr = (int(mn) * 100 - 1) / (100 - uniqueness);
  const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
  const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
  const __mmask32 near0 = _mm512_cmpgt_epi16_mask(iota, lo) & _mm512_cmpgt_epi16_mask(hi, iota);
  const __mmask32 near1 = _mm512_cmpgt_epi16_mask(iota32, lo) & _mm512_cmpgt_epi16_mask(hi, iota32);
  return (_mm512_mask_cmple_epi16_mask(m0 & __mmask32(~near0), v0, tv) |
          _mm512_mask_cmple_epi16_mask(m1 & __mmask32(~near1), v1, tv)) == 0;
}

/// Lanes below n (1 <= n; n >= 32: all).
HOLOSCENE_AVX512 HOLOSCENE_INLINE __mmask32 lanes32(int n) {
  return n >= 32 ? __mmask32(0xFFFFFFFFu) : __mmask32((1u << n) - 1u);
}

/// Left-right bookkeeping of pixel x's sums s (in memory): for k in [kmin, kmax], mr[o + k] = min(mr[o + k], s[k])
/// and ir[o + k] = k where s[k] is smaller (first k wins ties, scanning left to right).
HOLOSCENE_AVX512 HOLOSCENE_INLINE void wta_lr_update(const int16_t* s, int16_t* mr, int16_t* ir, int o, int kmin,
                                                     int kmax, __m512i iota) {
  const __m512i step = _mm512_set1_epi16(32);
  __m512i kv = _mm512_add_epi16(iota, _mm512_set1_epi16(int16_t(kmin)));
  for (int k = kmin; k <= kmax; k += 32) {
    const __mmask32 lm = lanes32(kmax + 1 - k);
    const __m512i sv = _mm512_maskz_loadu_epi16(lm, s + k);
    const __m512i rv = _mm512_maskz_loadu_epi16(lm, mr + o + k);
    const __mmask32 lt = _mm512_mask_cmpgt_epi16_mask(lm, rv, sv);
    _mm512_mask_storeu_epi16(mr + o + k, lt, sv);
    _mm512_mask_storeu_epi16(ir + o + k, lt, kv);
    kv = _mm512_add_epi16(kv, step);
  }
}

}  // namespace holoscene::stereo::detail
#endif
