// SGM kernels: winner-take-all with subpixel refinement, uniqueness and left-right checks (scalar, AVX2 and
// AVX-512 variants, identical results).
#include <algorithm>
#include <climits>
#include <cstdlib>
#include <limits>

#include "sgm_simd.hpp"
#include "sgm_wta_avx512.hpp"

namespace holoscene::stereo::detail {

// Winner-take-all

// Both variants compute exactly the same result; wta_row picks the AVX2 one when the CPU has it.
// Per pixel: best k = first index of the smallest S; uniqueness against the smallest S more than 1 away;
// the right image's best k for pixel xr = x - dmin - k (first k on ties) for the left-right check.
namespace {

HOLOSCENE_INLINE void wta_finish(const int16_t* S, int W, int D, const WtaParams& p, const int16_t* best,
                                 const int16_t* ir, float* disp) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  float* weak = p.lr_max_diff >= 0 ? p.weak : nullptr;
  for (int x = 0; x < W; ++x) {
    const int bb = best[x], b = bb >= 0 ? bb : -2 - bb;  // -2 - b: not unique
    if (bb < 0 && !weak) {
      disp[x] = nan;
      continue;
    }
    const int16_t* s = S + size_t(x) * D;
    float off = 0.f;
    if (p.subpixel && b > 0 && b < D - 1) off = parabola_offset(s[b - 1], s[b], s[b + 1]);
    disp[x] = float(p.dmin + b) + off;
    if (p.lr_max_diff >= 0) {
      const int xr = x - p.dmin - b;
      const int e = xr >= 0 && xr < W ? std::abs(int(ir[W - 1 - xr]) - b) : 0;
      // weak: rejected, but by no more than the uniqueness check and 1 px over the left-right tolerance
      if (weak) weak[x] = e <= p.lr_max_diff + 1 && (bb < 0 || e > p.lr_max_diff) ? disp[x] : nan;
      if (e > p.lr_max_diff) disp[x] = nan;
    }
    if (bb < 0) disp[x] = nan;
  }
}

}  // namespace

void wta_row_scalar(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work) {
  const int W = width, D = ndisp, dmin = p.dmin;
  int16_t* mr = work;          // right-image smallest S, index W - 1 - xr
  int16_t* ir = work + W;      // its k
  int16_t* best = work + 2 * W;
  for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
  for (int x = 0; x < W; ++x) {
    const int16_t* s = S + size_t(x) * D;
    int16_t mn = SHRT_MAX;
    int b = 0;
    for (int d = 0; d < D; ++d)
      if (s[d] < mn) mn = s[d], b = d;
    if (p.lr_max_diff >= 0) {
      const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
      const int o = W - 1 - x + dmin;
      for (int k = kmin; k <= kmax; ++k)
        if (s[k] < mr[o + k]) mr[o + k] = s[k], ir[o + k] = int16_t(k);
    }
    bool ok = true;
    if (p.uniqueness > 0) {
      int16_t m2 = SHRT_MAX;
      for (int d = 0; d < D; ++d)
        if (std::abs(d - b) > 1) m2 = std::min(m2, s[d]);
      if (int(m2) * (100 - p.uniqueness) < int(mn) * 100) ok = false;
    }
    best[x] = int16_t(ok ? b : -2 - b);
  }
  wta_finish(S, W, D, p, best, ir, disp);
}

#if HOLOSCENE_X86_KERNELS
HOLOSCENE_AVX2 void wta_row_avx2(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp,
                                 int16_t* work) {
  const int W = width, D = ndisp, dmin = p.dmin, Dv = D & ~15;
  int16_t* mr = work;
  int16_t* ir = work + W;
  int16_t* best = work + 2 * W;
  for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
  const __m256i big = _mm256_set1_epi16(SHRT_MAX);
  const __m256i iota = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m256i sixteen = _mm256_set1_epi16(16);
  for (int x = 0; x < W; ++x) {
    const int16_t* s = S + size_t(x) * D;
    // smallest S
    __m256i m = big;
    for (int d = 0; d < Dv; d += 16) m = _mm256_min_epi16(m, _mm256_loadu_si256((const __m256i*)(s + d)));
    __m128i h = _mm_min_epi16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
    h = _mm_min_epi16(h, _mm_shuffle_epi32(h, 0x4E));
    h = _mm_min_epi16(h, _mm_shuffle_epi32(h, 0xB1));
    h = _mm_min_epi16(h, _mm_srli_epi32(h, 16));
    int16_t mn = int16_t(_mm_cvtsi128_si32(h));
    for (int d = Dv; d < D; ++d) mn = std::min(mn, s[d]);
    // its first index
    int b = -1;
    const __m256i mv = _mm256_set1_epi16(mn);
    for (int d = 0; d < Dv; d += 16) {
      const unsigned msk =
          unsigned(_mm256_movemask_epi8(_mm256_cmpeq_epi16(_mm256_loadu_si256((const __m256i*)(s + d)), mv)));
      if (msk) {
        b = d + int(__builtin_ctz(msk)) / 2;
        break;
      }
    }
    if (b < 0) {
      b = Dv;
      while (s[b] != mn) ++b;
    }
    if (p.lr_max_diff >= 0) {
      const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
      const int o = W - 1 - x + dmin;
      int k = kmin;
      __m256i kv = _mm256_add_epi16(iota, _mm256_set1_epi16(int16_t(kmin)));
      for (; k + 16 <= kmax + 1; k += 16) {
        const __m256i sv = _mm256_loadu_si256((const __m256i*)(s + k));
        const __m256i rv = _mm256_loadu_si256((const __m256i*)(mr + o + k));
        const __m256i iv = _mm256_loadu_si256((const __m256i*)(ir + o + k));
        const __m256i lt = _mm256_cmpgt_epi16(rv, sv);
        _mm256_storeu_si256((__m256i*)(mr + o + k), _mm256_min_epi16(rv, sv));
        _mm256_storeu_si256((__m256i*)(ir + o + k), _mm256_blendv_epi8(iv, kv, lt));
        kv = _mm256_add_epi16(kv, sixteen);
      }
      for (; k <= kmax; ++k)
        if (s[k] < mr[o + k]) mr[o + k] = s[k], ir[o + k] = int16_t(k);
    }
    bool ok = true;
    if (p.uniqueness > 0) {
      const __m256i lo = _mm256_set1_epi16(int16_t(b - 2)), hi = _mm256_set1_epi16(int16_t(b + 2));
      __m256i dv;
      int16_t m2 = SHRT_MAX;
      {
        __m256i acc = big;
        dv = iota;
        for (int d = 0; d < Dv; d += 16) {
          const __m256i v = _mm256_loadu_si256((const __m256i*)(s + d));
          const __m256i near = _mm256_and_si256(_mm256_cmpgt_epi16(dv, lo), _mm256_cmpgt_epi16(hi, dv));
          acc = _mm256_min_epi16(acc, _mm256_blendv_epi8(v, big, near));
          dv = _mm256_add_epi16(dv, sixteen);
        }
        __m128i g = _mm_min_epi16(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
        g = _mm_min_epi16(g, _mm_shuffle_epi32(g, 0x4E));
        g = _mm_min_epi16(g, _mm_shuffle_epi32(g, 0xB1));
        g = _mm_min_epi16(g, _mm_srli_epi32(g, 16));
        m2 = int16_t(_mm_cvtsi128_si32(g));
      }
      for (int d = Dv; d < D; ++d)
        if (std::abs(d - b) > 1) m2 = std::min(m2, s[d]);
      if (int(m2) * (100 - p.uniqueness) < int(mn) * 100) ok = false;
    }
    best[x] = int16_t(ok ? b : -2 - b);
  }
  wta_finish(S, W, D, p, best, ir, disp);
}

HOLOSCENE_AVX512 void wta_row_avx512(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp,
                                     int16_t* work) {
  const int W = width, D = ndisp, dmin = p.dmin;
  int16_t* mr = work;
  int16_t* ir = work + W;
  int16_t* best = work + 2 * W;
  for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
  const __m512i big = _mm512_set1_epi16(SHRT_MAX);
  const __m512i iota = wta_iota();
  const __m512i step = _mm512_set1_epi16(32);
  if (D <= 64) {
    // the same decisions without data-dependent branches: both halves of the vector compared at once
    const __mmask32 L0 = lanes32(D), L1 = D > 32 ? lanes32(D - 32) : __mmask32(0);
    const __m512i iota32 = _mm512_add_epi16(iota, step);
    for (int x = 0; x < W; ++x) {
      const int16_t* s = S + size_t(x) * D;
      const __m512i v0 = _mm512_mask_loadu_epi16(big, L0, s);
      const __m512i v1 = _mm512_mask_loadu_epi16(big, L1, s + 32);
      int16_t mn;
      const int b = wta_best64(v0, v1, L0, L1, &mn);
      if (p.lr_max_diff >= 0) {
        const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
        wta_lr_update(s, mr, ir, W - 1 - x + dmin, kmin, kmax, iota);
      }
      const bool ok = !(p.uniqueness > 0 && mn > 0) || wta_unique64(v0, v1, L0, L1, mn, b, p.uniqueness, iota, iota32);
      best[x] = int16_t(ok ? b : -2 - b);
    }
    wta_finish(S, W, D, p, best, ir, disp);
    return;
  }
  for (int x = 0; x < W; ++x) {
    const int16_t* s = S + size_t(x) * D;
    __m512i m = big;
    for (int d = 0; d < D; d += 32) m = _mm512_min_epi16(m, _mm512_mask_loadu_epi16(big, lanes32(D - d), s + d));
    const int16_t mn = hmin_epi16_512(m);
    const __m512i mv = _mm512_set1_epi16(mn);
    int b = 0;
    for (int d = 0; d < D; d += 32) {
      const __mmask32 lm = lanes32(D - d);
      const __mmask32 eq = _mm512_mask_cmpeq_epi16_mask(lm, _mm512_mask_loadu_epi16(big, lm, s + d), mv);
      if (eq) {
        b = d + int(__builtin_ctz(unsigned(eq)));
        break;
      }
    }
    if (p.lr_max_diff >= 0) {
      const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
      wta_lr_update(s, mr, ir, W - 1 - x + dmin, kmin, kmax, iota);
    }
    bool ok = true;
    if (p.uniqueness > 0 && mn > 0) {
      // some S[d] with |d - b| > 1 and S[d] * (100 - u) < mn * 100, i.e. S[d] <= thr (as wta_unique64, over
      // any number of vectors, stopping at the first hit)
      const int thr = (int(mn) * 100 - 1) / (100 - p.uniqueness);
      const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
      const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
      __m512i dv = iota;
      for (int d = 0; d < D && ok; d += 32) {
        const __mmask32 lm = lanes32(D - d);
        const __m512i v = _mm512_maskz_loadu_epi16(lm, s + d);
        const __mmask32 near = _mm512_cmpgt_epi16_mask(dv, lo) & _mm512_cmpgt_epi16_mask(hi, dv);
        if (_mm512_mask_cmple_epi16_mask(lm & __mmask32(~near), v, tv)) ok = false;
        dv = _mm512_add_epi16(dv, step);
      }
    }
    best[x] = int16_t(ok ? b : -2 - b);
  }
  wta_finish(S, W, D, p, best, ir, disp);
}

#endif  // HOLOSCENE_X86_KERNELS

void wta_row(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work) {
#if HOLOSCENE_X86_KERNELS
  if (cpu_has_avx512()) return wta_row_avx512(S, width, ndisp, p, disp, work);
  if (cpu_has_avx2()) return wta_row_avx2(S, width, ndisp, p, disp, work);
#endif
  wta_row_scalar(S, width, ndisp, p, disp, work);
}
}  // namespace holoscene::stereo::detail
