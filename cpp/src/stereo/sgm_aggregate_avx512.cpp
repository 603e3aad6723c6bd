// SGM kernels: hand-written AVX-512BW path aggregation for uint8 path costs (8- and 4-path modes), with the
// streaming-store and the fused winner-take-all variants. Without the x86 kernels the entry points return
// false and the portable kernels of sgm_aggregate.cpp run.
#include <algorithm>
#include <climits>
#include <cstdlib>
#include <limits>
#include <type_traits>

#include "sgm_simd.hpp"
#include "sgm_wta_avx512.hpp"

namespace holoscene::stereo::detail {

#if HOLOSCENE_X86_KERNELS
// Hand-written AVX-512BW variant of pass_row_fused for uint8 path costs: same arithmetic, but the four
// per-pixel minimum reductions (a third of the auto-vectorised loop's time) are done jointly.

namespace {

HOLOSCENE_AVX512 inline __mmask64 lanes64(int n) {
  return n >= 64 ? ~__mmask64(0) : ((__mmask64(1) << n) - 1);
}

// Minima of the 64 u8 lanes of a, b, c, d -> out[0..3].
HOLOSCENE_AVX512 inline void hmin4_epu8(__m512i a, __m512i b, __m512i c, __m512i d, int* out) {
  const __m256i a2 = _mm256_min_epu8(_mm512_castsi512_si256(a), _mm512_extracti64x4_epi64(a, 1));
  const __m256i b2 = _mm256_min_epu8(_mm512_castsi512_si256(b), _mm512_extracti64x4_epi64(b, 1));
  const __m256i c2 = _mm256_min_epu8(_mm512_castsi512_si256(c), _mm512_extracti64x4_epi64(c, 1));
  const __m256i d2 = _mm256_min_epu8(_mm512_castsi512_si256(d), _mm512_extracti64x4_epi64(d, 1));
  // ab: low 128 = a's halves, high 128 = b's halves (min), likewise cd
  const __m256i ab = _mm256_min_epu8(_mm256_permute2x128_si256(a2, b2, 0x20), _mm256_permute2x128_si256(a2, b2, 0x31));
  const __m256i cd = _mm256_min_epu8(_mm256_permute2x128_si256(c2, d2, 0x20), _mm256_permute2x128_si256(c2, d2, 0x31));
  // per 128-bit lane: [a or b (8 bytes) | c or d (8 bytes)]
  __m256i x = _mm256_min_epu8(_mm256_unpacklo_epi64(ab, cd), _mm256_unpackhi_epi64(ab, cd));
  x = _mm256_min_epu8(x, _mm256_srli_epi64(x, 32));
  x = _mm256_min_epu8(x, _mm256_srli_epi64(x, 16));
  x = _mm256_min_epu8(x, _mm256_srli_epi64(x, 8));
  const __m128i lo = _mm256_castsi256_si128(x), hi = _mm256_extracti128_si256(x, 1);
  out[0] = _mm_extract_epi8(lo, 0);
  out[2] = _mm_extract_epi8(lo, 8);
  out[1] = _mm_extract_epi8(hi, 0);
  out[3] = _mm_extract_epi8(hi, 8);
}

// The winner-take-all of one pixel x whose D sums are in px (lanes >= D not read), wmin = their minimum per
// lane (SHRT_MAX beyond D): wta_row_avx512's decisions for any D, with the left-right bookkeeping following the
// scan direction s (right to left: the last k seen wins ties, which is the first k of a left-to-right scan).
HOLOSCENE_AVX512 inline void wta_pixel_any(const int16_t* px, int D, int W, int x, int s, __m512i wmin, int dmin,
                                           int uniq, int lr, bool sub, int16_t* mr, int16_t* ir, float* disp,
                                           int16_t* best, bool weak) {
  const __m512i big = _mm512_set1_epi16(SHRT_MAX);
  const __m512i iota = wta_iota();
  const __m512i step = _mm512_set1_epi16(32);
  const int16_t mn = hmin_epi16_512(wmin);
  const __m512i mv = _mm512_set1_epi16(mn);
  int b = 0;
  for (int d = 0; d < D; d += 32) {
    const __mmask32 lm = lanes32(D - d);
    const __mmask32 eq = _mm512_mask_cmpeq_epi16_mask(lm, _mm512_mask_loadu_epi16(big, lm, px + d), mv);
    if (eq) {
      b = d + int(__builtin_ctz(unsigned(eq)));
      break;
    }
  }
  if (lr >= 0) {
    const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
    const int o = W - 1 - x + dmin;
    __m512i kv = _mm512_add_epi16(iota, _mm512_set1_epi16(int16_t(kmin)));
    for (int k = kmin; k <= kmax; k += 32) {
      const __mmask32 lm = lanes32(kmax + 1 - k);
      const __m512i sv = _mm512_maskz_loadu_epi16(lm, px + k);
      const __m512i rv = _mm512_maskz_loadu_epi16(lm, mr + o + k);
      const __mmask32 u = s > 0 ? _mm512_mask_cmpgt_epi16_mask(lm, rv, sv) : _mm512_mask_cmpge_epi16_mask(lm, rv, sv);
      _mm512_mask_storeu_epi16(mr + o + k, u, sv);
      _mm512_mask_storeu_epi16(ir + o + k, u, kv);
      kv = _mm512_add_epi16(kv, step);
    }
  }
  bool ok = true;
  if (uniq > 0 && mn > 0) {
    const int thr = (int(mn) * 100 - 1) / (100 - uniq);
    const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
    const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
    __m512i dv = iota;
    for (int d = 0; d < D && ok; d += 32) {
      const __mmask32 lm = lanes32(D - d);
      const __m512i v = _mm512_maskz_loadu_epi16(lm, px + d);
      const __mmask32 near = _mm512_cmpgt_epi16_mask(dv, lo) & _mm512_cmpgt_epi16_mask(hi, dv);
      if (_mm512_mask_cmple_epi16_mask(lm & __mmask32(~near), v, tv)) ok = false;
      dv = _mm512_add_epi16(dv, step);
    }
  }
  if (ok || weak) {  // a pixel that is not unique may still be weak (the final loop decides)
    float off = 0.f;
    if (sub && b > 0 && b < D - 1) off = parabola_offset(px[b - 1], px[b], px[b + 1]);
    disp[x] = float(dmin + b) + off;
  } else {
    disp[x] = std::numeric_limits<float>::quiet_NaN();
  }
  best[x] = int16_t(ok ? b : -2 - b);
}

// One direction on one 64-lane chunk: returns the new path costs (masked-out lanes: 0xFF).
HOLOSCENE_AVX512 inline __m512i path_chunk(const uint8_t* l, uint8_t* o, __mmask64 m, __m512i cd, __m512i p1v,
                                               __m512i basev, __m512i mnv) {
  const __m512i l0 = _mm512_maskz_loadu_epi8(m, l);
  const __m512i lm = _mm512_maskz_loadu_epi8(m, l - 1);
  const __m512i lp = _mm512_maskz_loadu_epi8(m, l + 1);
  const __m512i nb = _mm512_add_epi8(_mm512_min_epu8(lm, lp), p1v);
  __m512i v = _mm512_min_epu8(_mm512_min_epu8(l0, nb), basev);
  v = _mm512_add_epi8(_mm512_sub_epi8(v, mnv), cd);
  _mm512_mask_storeu_epi8(o, m, v);
  return v;
}

// kStream: srow is 64-byte aligned and D % 32 == 0, so every int16 chunk of the sums is a
// whole cache line, written with non-temporal stores (straight to the volume, no read-for-ownership).
// kRegH (D <= 64): the horizontal path's previous vector stays in a register, its d -+ 1 neighbours made by
// lane shifts (sentinels as in the buffer: 0 at a path's start, big8 after), instead of reloading at +-1
// byte the vector just stored (a store-forwarding stall on the row's serial dependency chain).
// kWta (only with kAdd): the winner-take-all of wta_row_avx512 is done on the pixel's sums (srow is not
// written): disp gets the row's disparities, work (see pass_row_wta) the left-right bookkeeping, which follows
// the scan order (first minimal k on ties either way). With kRegH (D <= 64) the sums stay in registers; else
// (any D) they go to a one-pixel scratch in L1 (after the three work arrays) instead of a row of W * D sums.
// kDirs: the pass's local direction bits present (1 horizontal, 2 diagonal, 4 vertical, 8 anti-diagonal): 0xF and
// 0x5 are the 8- and 4-path modes; the other subsets are the stages of a pass split between threads (sgm.cpp).
template <bool kAdd, unsigned kDirs, bool kStream = false, bool kRegH = false, bool kWta = false>
HOLOSCENE_AVX512 __attribute__((noinline)) void pass_row_u8_avx512_impl(PassState& st, int y, const uint8_t* crow, const int16_t* sin,
                                                  int16_t* srow, const WtaParams* wp = nullptr,
                                                  float* disp = nullptr, int16_t* work = nullptr) {
  constexpr bool kH = kDirs & 1u, kA = kDirs & 2u, kV = kDirs & 4u, kB = kDirs & 8u;
  static_assert(!kWta || (kAdd && !kStream), "kWta needs kAdd");
  static_assert(!kRegH || kH, "kRegH needs the horizontal direction");
  const int W = st.W, D = st.D, Ds = st.Ds, s = st.sign;
  // winner-take-all state (kWta)
  const float wnan = std::numeric_limits<float>::quiet_NaN();
  const __m512i wbig = _mm512_set1_epi16(SHRT_MAX);
  const __m512i wiota = wta_iota();
  const __m512i wiota32 = _mm512_add_epi16(wiota, _mm512_set1_epi16(32));
  int16_t *mr = nullptr, *ir = nullptr, *best = nullptr, *px = nullptr;
  int wdmin = 0, wuniq = 0, wlr = -1;
  bool wsub = false;
  float* wweak = nullptr;
  if (kWta) {
    mr = work + kWtaPad;
    ir = mr + W + kWtaPad;
    best = ir + W + kWtaPad;
    px = best + W + kWtaPad;
    px += ((64 - (reinterpret_cast<uintptr_t>(px) & 63u)) & 63u) / sizeof(int16_t);
    for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
    wdmin = wp->dmin, wuniq = wp->uniqueness, wlr = wp->lr_max_diff, wsub = wp->subpixel;
    wweak = wlr >= 0 ? wp->weak : nullptr;
  }
  const __m512i big8v = _mm512_set1_epi8(char(255 - st.pen.p1));  // PassState's big8
  const __m512i idx_up = _mm512_set_epi64(5, 4, 3, 2, 1, 0, 15, 14);
  const __m512i idx_dn = _mm512_set_epi64(9, 8, 7, 6, 5, 4, 3, 2);
  __m512i hprev = _mm512_setzero_si512(), hfill = _mm512_setzero_si512();
  const bool first = !st.started;
  st.started = true;
  const int pb = st.cur ^ 1, cb = st.cur;
  const uint8_t* irow = st.img + size_t(y) * W;
  const uint8_t* iprev = first ? irow : st.img + size_t(y - s) * W;
  const int16_t* p2t = st.pen.p2_table;
  const __m512i p1v = _mm512_set1_epi8(char(st.pen.p1));
  const __m512i ff = _mm512_set1_epi8(char(0xFF));
  uint8_t* zp = st.zeros8.data() + 1;
  uint8_t *pA = nullptr, *cA = nullptr, *pB = nullptr, *cB = nullptr;
  int16_t *mA = nullptr, *nA = nullptr, *mB = nullptr, *nB = nullptr;
  uint8_t *pV = nullptr, *cV = nullptr;
  int16_t *mV = nullptr, *nV = nullptr;
  if (kV) {
    pV = st.rowbuf8[1][pb].data(), cV = st.rowbuf8[1][cb].data();
    mV = st.rowmin[1][pb].data(), nV = st.rowmin[1][cb].data();
  }
  if (kA) {
    pA = st.rowbuf8[0][pb].data(), cA = st.rowbuf8[0][cb].data();
    mA = st.rowmin[0][pb].data(), nA = st.rowmin[0][cb].data();
  }
  if (kB) {
    pB = st.rowbuf8[2][pb].data(), cB = st.rowbuf8[2][cb].data();
    mB = st.rowmin[2][pb].data(), nB = st.rowmin[2][cb].data();
  }
  int hb = 0, hmin = 0;
  for (int i = 0; i < W; ++i) {
    const int x = s > 0 ? i : W - 1 - i;
    const uint8_t* c = crow + size_t(x) * D;
    const int16_t* prev = kAdd ? sin + size_t(x) * D : nullptr;
    int16_t* acc = srow + size_t(x) * D;
    if (kAdd) {
      // D <= 64: a few pixels ahead into L1 (non-temporal); wider pixels: a fixed ~3 KB ahead into L2, since
      // a pixel-count distance puts too many lines in flight at D = 256 (measured: NTA at 12 pixels was
      // slower than no prefetch there, L2 at 3 KB ~20 % faster)
      const bool wide = D > 64;
      const int xp = x + s * (wide ? std::max(1, kPrefetchBytesWide / (2 * D)) : kPrefetchPixels);
      if (xp >= 0 && xp < W) {
        const char* pf = reinterpret_cast<const char*>(sin + size_t(xp) * D);
        if (wide)
          for (int b = 0; b < 2 * D; b += 64) _mm_prefetch(pf + b, _MM_HINT_T1);
        else
          for (int b = 0; b < 2 * D; b += 64) _mm_prefetch(pf + b, _MM_HINT_NTA);
      }
    }
    const int ip = irow[x];
    // horizontal
    uint8_t* oH = zp;
    const uint8_t* lH = zp;
    int mnH = 0, bH = 255;
    if (kH) oH = st.hbuf8[hb ^ 1].data() + 1;
    if (kH && i > 0) {
      lH = st.hbuf8[hb].data() + 1;
      mnH = hmin;
      bH = std::min(mnH + p2t[std::abs(ip - int(irow[x - s]))], 255);
    }
    // vertical
    uint8_t* oV = zp;
    const uint8_t* lV = zp;
    int mnV = 0, bV = 255;
    if (kV) oV = cV + size_t(x) * Ds + 1;
    if (kV && !first) {
      lV = pV + size_t(x) * Ds + 1;
      mnV = mV[x];
      bV = std::min(mnV + p2t[std::abs(ip - int(iprev[x]))], 255);
    }
    // diagonals
    uint8_t *oA = zp, *oB = zp;
    const uint8_t *lA = zp, *lB = zp;
    int mnA = 0, bA = 255, mnB = 0, bB = 255;
    {
      if (kA) oA = cA + size_t(x) * Ds + 1;
      if (kB) oB = cB + size_t(x) * Ds + 1;
      const int xa = x - s, xb = x + s;
      if (kA && !first && xa >= 0 && xa < W) {
        lA = pA + size_t(xa) * Ds + 1;
        mnA = mA[xa];
        bA = std::min(mnA + p2t[std::abs(ip - int(iprev[xa]))], 255);
      }
      if (kB && !first && xb >= 0 && xb < W) {
        lB = pB + size_t(xb) * Ds + 1;
        mnB = mB[xb];
        bB = std::min(mnB + p2t[std::abs(ip - int(iprev[xb]))], 255);
      }
    }
    const __m512i bHv = _mm512_set1_epi8(char(bH)), mHv = _mm512_set1_epi8(char(mnH));
    const __m512i bVv = _mm512_set1_epi8(char(bV)), mVv = _mm512_set1_epi8(char(mnV));
    const __m512i bAv = _mm512_set1_epi8(char(bA)), mAv = _mm512_set1_epi8(char(mnA));
    const __m512i bBv = _mm512_set1_epi8(char(bB)), mBv = _mm512_set1_epi8(char(mnB));
    __m512i minH = ff, minV = ff, minA = ff, minB = ff;
    __m512i wmin = wbig;
    for (int d = 0; d < D; d += 64) {
      const __mmask64 m = lanes64(D - d);
      const __m512i cd = _mm512_maskz_loadu_epi8(m, c + d);
      __m512i vH = ff, vV = ff;
      if (!kH) {
      } else if (kRegH) {
        // up[d] = prev[d - 1], dn[d] = prev[d + 1]; beyond the ends: hfill / the big8 lanes >= D of hprev
        const __m512i up = _mm512_alignr_epi8(hprev, _mm512_permutex2var_epi64(hprev, idx_up, hfill), 15);
        const __m512i dn = _mm512_alignr_epi8(_mm512_permutex2var_epi64(hprev, idx_dn, hfill), hprev, 1);
        const __m512i nb = _mm512_add_epi8(_mm512_min_epu8(up, dn), p1v);
        vH = _mm512_min_epu8(_mm512_min_epu8(hprev, nb), bHv);
        vH = _mm512_add_epi8(_mm512_sub_epi8(vH, mHv), cd);
        hprev = _mm512_mask_mov_epi8(big8v, m, vH);
        hfill = big8v;
      } else {
        vH = path_chunk(lH + d, oH + d, m, cd, p1v, bHv, mHv);
      }
      if (kV) vV = path_chunk(lV + d, oV + d, m, cd, p1v, bVv, mVv);
      if (kH) minH = _mm512_mask_min_epu8(minH, m, minH, vH);
      if (kV) minV = _mm512_mask_min_epu8(minV, m, minV, vV);
      // widen and sum into int16 (pairs first, as the 8- and 4-path modes were measured)
      __m512i s0 = _mm512_setzero_si512(), s1 = _mm512_setzero_si512();
      if (kH && kV) {
        s0 = _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_castsi512_si256(vH)),
                              _mm512_cvtepu8_epi16(_mm512_castsi512_si256(vV)));
        s1 = _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vH, 1)),
                              _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vV, 1)));
      } else if (kH || kV) {
        const __m512i v = kH ? vH : vV;
        s0 = _mm512_cvtepu8_epi16(_mm512_castsi512_si256(v));
        s1 = _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(v, 1));
      }
      __m512i vA = ff, vB = ff;
      if (kA) vA = path_chunk(lA + d, oA + d, m, cd, p1v, bAv, mAv), minA = _mm512_mask_min_epu8(minA, m, minA, vA);
      if (kB) vB = path_chunk(lB + d, oB + d, m, cd, p1v, bBv, mBv), minB = _mm512_mask_min_epu8(minB, m, minB, vB);
      if (kA && kB) {
        s0 = _mm512_add_epi16(s0, _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_castsi512_si256(vA)),
                                                   _mm512_cvtepu8_epi16(_mm512_castsi512_si256(vB))));
        s1 = _mm512_add_epi16(s1, _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vA, 1)),
                                                   _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vB, 1))));
      } else if (kA || kB) {
        const __m512i v = kA ? vA : vB;
        s0 = _mm512_add_epi16(s0, _mm512_cvtepu8_epi16(_mm512_castsi512_si256(v)));
        s1 = _mm512_add_epi16(s1, _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(v, 1)));
      }
      const int n = std::min(64, D - d);
      const __mmask32 m0 = n >= 32 ? ~__mmask32(0) : __mmask32((1u << n) - 1u);
      const __mmask32 m1 = n >= 64 ? ~__mmask32(0) : (n <= 32 ? __mmask32(0) : __mmask32((1u << (n - 32)) - 1u));
      if (kAdd) {
        s0 = _mm512_add_epi16(s0, _mm512_maskz_loadu_epi16(m0, prev + d));
        s1 = _mm512_add_epi16(s1, _mm512_maskz_loadu_epi16(m1, prev + d + 32));
      }
      if (kWta && !kRegH) {
        // the pixel's sums to the scratch, their running minimum in a register
        _mm512_mask_storeu_epi16(px + d, m0, s0);
        _mm512_mask_storeu_epi16(px + d + 32, m1, s1);
        wmin = _mm512_min_epi16(wmin, _mm512_min_epi16(_mm512_mask_mov_epi16(wbig, m0, s0),
                                                       _mm512_mask_mov_epi16(wbig, m1, s1)));
      } else if (kWta) {
        // as wta_row_avx512 (D <= 64), lanes >= D set to SHRT_MAX
        const __m512i v0 = _mm512_mask_mov_epi16(wbig, m0, s0);
        const __m512i v1 = _mm512_mask_mov_epi16(wbig, m1, s1);
        int16_t mn;
        const int b = wta_best64(v0, v1, m0, m1, &mn);
        if (wlr >= 0) {
          // wta_lr_update on the sums in registers, with the tie rule of the scan direction
          const int kmin = std::max(0, x - wdmin - (W - 1)), kmax = std::min(D - 1, x - wdmin);
          if (kmin <= kmax) {
            const int o = W - 1 - x + wdmin;  // >= -63: lanes below kmin are masked off
            const uint64_t rng = (kmax >= 63 ? ~uint64_t(0) : ((uint64_t(1) << (kmax + 1)) - 1)) &
                                 ~((uint64_t(1) << kmin) - 1);
            const __mmask32 r0 = __mmask32(rng), r1 = __mmask32(rng >> 32);
            const __m512i rv0 = _mm512_maskz_loadu_epi16(r0, mr + o);
            const __m512i rv1 = _mm512_maskz_loadu_epi16(r1, mr + o + 32);
            // scan left to right: first k wins ties (S < mr); right to left: the last one seen (S <= mr)
            const __mmask32 u0 = s > 0 ? _mm512_mask_cmpgt_epi16_mask(r0, rv0, v0)
                                       : _mm512_mask_cmpge_epi16_mask(r0, rv0, v0);
            const __mmask32 u1 = s > 0 ? _mm512_mask_cmpgt_epi16_mask(r1, rv1, v1)
                                       : _mm512_mask_cmpge_epi16_mask(r1, rv1, v1);
            _mm512_mask_storeu_epi16(mr + o, u0, v0);
            _mm512_mask_storeu_epi16(mr + o + 32, u1, v1);
            _mm512_mask_storeu_epi16(ir + o, u0, wiota);
            _mm512_mask_storeu_epi16(ir + o + 32, u1, wiota32);
          }
        }
        const bool ok = !(wuniq > 0 && mn > 0) || wta_unique64(v0, v1, m0, m1, mn, b, wuniq, wiota, wiota32);
        if (ok || wweak) {  // a pixel that is not unique may still be weak (the final loop decides)
          float off = 0.f;
          if (wsub && b > 0 && b < D - 1) {
            // S[b - 1], S[b], S[b + 1] picked from the two vectors
            const __m512i idx = _mm512_add_epi16(_mm512_set1_epi16(int16_t(b - 1)), wiota);
            const __m128i t = _mm512_castsi512_si128(_mm512_permutex2var_epi16(v0, idx, v1));
            off = parabola_offset(int16_t(_mm_extract_epi16(t, 0)), int16_t(_mm_extract_epi16(t, 1)),
                                  int16_t(_mm_extract_epi16(t, 2)));
          }
          disp[x] = float(wdmin + b) + off;
          best[x] = int16_t(ok ? b : -2 - b);
        } else {
          disp[x] = wnan;
          best[x] = int16_t(-2 - b);
        }
      } else if (kStream) {
        // D % 32 == 0: each mask is all or nothing
        if (m0) _mm512_stream_si512(reinterpret_cast<__m512i*>(acc + d), s0);
        if (m1) _mm512_stream_si512(reinterpret_cast<__m512i*>(acc + d + 32), s1);
      } else {
        _mm512_mask_storeu_epi16(acc + d, m0, s0);
        _mm512_mask_storeu_epi16(acc + d + 32, m1, s1);
      }
    }
    if (kWta && !kRegH)
      wta_pixel_any(px, D, W, x, s, wmin, wdmin, wuniq, wlr, wsub, mr, ir, disp, best, wweak != nullptr);
    int mins[4];
    hmin4_epu8(minH, minV, minA, minB, mins);
    if (kH) hmin = mins[0], hb ^= 1;
    if (kV) nV[x] = int16_t(mins[1]);
    if (kA) nA[x] = int16_t(mins[2]);
    if (kB) nB[x] = int16_t(mins[3]);
  }
  st.cur ^= 1;
  if (kWta && wlr >= 0)
    for (int x = 0; x < W; ++x) {  // as wta_finish (a pixel that is not unique has best -2 - b)
      const int bb = best[x], b = bb >= 0 ? bb : -2 - bb;
      if (bb < 0 && !wweak) continue;  // disp is NaN already
      const int xr = x - wdmin - b;
      const int e = xr >= 0 && xr < W ? std::abs(int(ir[W - 1 - xr]) - b) : 0;
      if (wweak) wweak[x] = e <= wlr + 1 && (bb < 0 || e > wlr) ? disp[x] : wnan;
      if (bb < 0 || e > wlr) disp[x] = wnan;
    }
}

// Every kernel variant stays a function of its own (noinline on the kernel): GCC inlining two variants into one
// dispatching function gave other, not faster code.
template <unsigned kDirs>
void dispatch_plain(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout) {
  constexpr bool kH = kDirs & 1u;
  const bool reg = kH && st.D <= 64;
  if (sin)
    reg ? pass_row_u8_avx512_impl<true, kDirs, false, kH>(st, y, crow, sin, sout)
        : pass_row_u8_avx512_impl<true, kDirs>(st, y, crow, sin, sout);
  else
    reg ? pass_row_u8_avx512_impl<false, kDirs, false, kH>(st, y, crow, sin, sout)
        : pass_row_u8_avx512_impl<false, kDirs>(st, y, crow, sin, sout);
}

template <unsigned kDirs>
void dispatch_stream(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* dst) {
  constexpr bool kH = kDirs & 1u;
  const bool reg = kH && st.D <= 64;
  if (sin)  // the last stage of a split pass: adds the earlier stages' partial sums (a cached ring slot)
    reg ? pass_row_u8_avx512_impl<true, kDirs, true, kH>(st, y, crow, sin, dst)
        : pass_row_u8_avx512_impl<true, kDirs, true>(st, y, crow, sin, dst);
  else
    reg ? pass_row_u8_avx512_impl<false, kDirs, true, kH>(st, y, crow, nullptr, dst)
        : pass_row_u8_avx512_impl<false, kDirs, true>(st, y, crow, nullptr, dst);
}

template <unsigned kDirs>
void dispatch_wta(PassState& st, int y, const uint8_t* crow, const int16_t* sin, const WtaParams& p, float* disp,
                  int16_t* work) {
  constexpr bool kH = kDirs & 1u;
  st.D <= 64 && kH ? pass_row_u8_avx512_impl<true, kDirs, false, kH, true>(st, y, crow, sin, nullptr, &p, disp, work)
                   : pass_row_u8_avx512_impl<true, kDirs, false, false, true>(st, y, crow, sin, nullptr, &p, disp, work);
}

/// Calls f.template operator()<kDirs>() for the kernel's masks: the 8- and 4-path modes (0xF, 0x5) and the
/// direction subsets of a pass split between threads (sgm.cpp). False for any other mask.
template <class F>
bool with_mask(unsigned mask, F&& f) {
  switch (mask) {
    case 0xFu: f(std::integral_constant<unsigned, 0xFu>()); return true;
    case 0x5u: f(std::integral_constant<unsigned, 0x5u>()); return true;
    case 0xAu: f(std::integral_constant<unsigned, 0xAu>()); return true;
    case 0x1u: f(std::integral_constant<unsigned, 0x1u>()); return true;
    case 0x2u: f(std::integral_constant<unsigned, 0x2u>()); return true;
    case 0x4u: f(std::integral_constant<unsigned, 0x4u>()); return true;
    case 0x8u: f(std::integral_constant<unsigned, 0x8u>()); return true;
    default: return false;
  }
}

bool avx512_pass_applies(const PassState& st) {
  return cpu_has_avx512() && st.narrow && !st.disable_avx512 &&
         with_mask(st.mask, [](auto) {});
}

}  // namespace

bool pass_row_u8_avx512(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout) {
  if (!avx512_pass_applies(st)) return false;
  return with_mask(st.mask, [&](auto dirs) { dispatch_plain<decltype(dirs)::value>(st, y, crow, sin, sout); });
}
#else
bool pass_row_u8_avx512(PassState&, int, const uint8_t*, const int16_t*, int16_t*) { return false; }
#endif

bool pass_row_stream(PassState& st, int y, int16_t* dst, const int16_t* sin) {
#if HOLOSCENE_X86_KERNELS
  if (!avx512_pass_applies(st) || st.D % 32 != 0 || (reinterpret_cast<uintptr_t>(dst) & 63u)) return false;
  const uint8_t* crow = row_costs(st, y);
  return with_mask(st.mask, [&](auto dirs) { dispatch_stream<decltype(dirs)::value>(st, y, crow, sin, dst); });
#else
  (void)st, (void)y, (void)dst, (void)sin;
  return false;
#endif
}

bool pass_row_wta(PassState& st, int y, const int16_t* sin, const WtaParams& p, float* disp, int16_t* work) {
#if HOLOSCENE_X86_KERNELS
  if (!avx512_pass_applies(st)) return false;
  const uint8_t* crow = row_costs(st, y);
  return with_mask(st.mask, [&](auto dirs) { dispatch_wta<decltype(dirs)::value>(st, y, crow, sin, p, disp, work); });
#else
  (void)st, (void)y, (void)sin, (void)p, (void)disp, (void)work;
  return false;
#endif
}
}  // namespace holoscene::stereo::detail
