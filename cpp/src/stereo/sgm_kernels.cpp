// Semi-Global Matching kernels: census, Hamming cost, path aggregation, winner-take-all, post-processing.
// Inner loops run over the disparity axis (contiguous) so GCC vectorises them; the hot functions are
// compiled in several ISA variants (target_clones) and dispatched at load time.
#include "sgm_kernels.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

#include <atomic>

#include "../core/parallel.hpp"

#if HOLOSCENE_X86_KERNELS
// GCC 12 warns about its own AVX-512 intrinsic headers (false positive, GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#define HOLOSCENE_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "arch=x86-64-v2", "default")))
#else
#define HOLOSCENE_CLONES
#endif
#define HOLOSCENE_INLINE inline __attribute__((always_inline))

namespace holoscene::stereo::detail {

#if HOLOSCENE_X86_KERNELS
bool cpu_has_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi");
  return ok;
}
bool cpu_has_avx512() {
  static const bool ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                         __builtin_cpu_supports("avx512vl");
  return ok;
}
#else
bool cpu_has_avx2() { return false; }
bool cpu_has_avx512() { return false; }
#endif

// ------------------------------------------------------------------------------------------------
// Census
HOLOSCENE_CLONES
void census_row(const uint8_t* const* rows, int width, int win_w, int win_h, uint64_t* out) {
  // rows[j] points to row (y - win_h/2 + j) of the image padded by win_w/2 columns on both sides.
  // Neighbour i (raster order, centre skipped) sets bit n - 1 - i; the bits are built 8 at a time in byte
  // lanes (bit position 8 * byte + b <-> neighbour n - 1 - 8 * byte - b), then widened into the words.
  const int rw = win_w / 2, rh = win_h / 2;
  const uint8_t* centre = rows[rh] + rw;
  const uint8_t* nbs[64];
  int n = 0;
  for (int j = 0; j < win_h; ++j)
    for (int i = 0; i < win_w; ++i)
      if (!(j == rh && i == rw)) nbs[n++] = rows[j] + i;
  uint8_t plane[1024];
  for (int x0 = 0; x0 < width; x0 += 1024) {
    const int len = std::min(1024, width - x0);
    uint64_t* o = out + x0;
    const uint8_t* cc = centre + x0;
    for (int x = 0; x < len; ++x) o[x] = 0;
    for (int byte = 0; byte * 8 < n; ++byte) {
      for (int x = 0; x < len; ++x) plane[x] = 0;
      for (int b = 0; b < 8; ++b) {
        const int i = n - 1 - 8 * byte - b;
        if (i < 0) break;
        const uint8_t* nb = nbs[i] + x0;
        const uint8_t bit = uint8_t(1u << b);
        for (int x = 0; x < len; ++x) plane[x] = uint8_t(plane[x] | (nb[x] < cc[x] ? bit : 0));
      }
      const int shift = 8 * byte;
      for (int x = 0; x < len; ++x) o[x] |= uint64_t(plane[x]) << shift;
    }
  }
}

void census_rows(const uint8_t* img, int width, int height, int win_w, int win_h, int y0, int y1, uint64_t* out) {
  const int rw = win_w / 2, rh = win_h / 2;
  const int pw = width + 2 * rw;
  // The window's rows padded horizontally (replicated border); vertical border by clamping the row index.
  std::vector<uint8_t> padded(size_t(win_h) * pw);
  const uint8_t* rows[16];
  for (int y = y0; y < y1; ++y) {
    for (int j = 0; j < win_h; ++j) {
      const uint8_t* src = img + size_t(std::clamp(y - rh + j, 0, height - 1)) * width;
      uint8_t* p = padded.data() + size_t(j) * pw;
      std::memset(p, src[0], rw);
      std::memcpy(p + rw, src, width);
      std::memset(p + rw + width, src[width - 1], rw);
      rows[j] = p;
    }
    census_row(rows, width, win_w, win_h, out + size_t(y) * width);
  }
}

void census(const uint8_t* img, int width, int height, int win_w, int win_h, uint64_t* out) {
  const int chunk = 16;
  holoscene::detail::parallel_for(0, (height + chunk - 1) / chunk, [&](int c) {
    census_rows(img, width, height, win_w, win_h, c * chunk, std::min(height, (c + 1) * chunk), out);
  });
}

// ------------------------------------------------------------------------------------------------
// Hamming cost
HOLOSCENE_INLINE void hamming_row_impl(const uint64_t* __restrict cl, const uint64_t* __restrict rev, int width,
                                      int ndisp, uint8_t* __restrict cost) {
  for (int x = 0; x < width; ++x) {
    const uint64_t c = cl[x];
    const uint64_t* r = rev + (width - 1 - x);
    uint8_t* o = cost + size_t(x) * ndisp;
    for (int k = 0; k < ndisp; ++k) o[k] = uint8_t(__builtin_popcountll(c ^ r[k]));
  }
}

#if HOLOSCENE_X86_KERNELS
// Vector popcount (AVX-512 VPOPCNTQ) variant, chosen at run time when the CPU has it.
__attribute__((target("avx512f,avx512bw,avx512vl,avx512vpopcntdq,popcnt,avx2,bmi2"))) void hamming_row_vpopcnt(
    const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost) {
  hamming_row_impl(cl, rev, width, ndisp, cost);
}
#endif

HOLOSCENE_CLONES
void hamming_row_generic(const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost) {
  hamming_row_impl(cl, rev, width, ndisp, cost);
}

void hamming_row(const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost) {
#if HOLOSCENE_X86_KERNELS
  static const bool vpop = __builtin_cpu_supports("avx512vpopcntdq") && cpu_has_avx512();
  if (vpop) return hamming_row_vpopcnt(cl, rev, width, ndisp, cost);
#endif
  hamming_row_generic(cl, rev, width, ndisp, cost);
}

void hamming_cost(const uint64_t* cl, const uint64_t* cr, int width, int height, int dmin, int ndisp,
                  uint8_t* cost) {
  holoscene::detail::parallel_for(0, height, [&](int y) {
    // rev[t] = cr(clamp(W - 1 - dmin - t)), so the right pixel of (x, k) is rev[W - 1 - x + k].
    std::vector<uint64_t> rev(size_t(width) + ndisp);
    const uint64_t* r = cr + size_t(y) * width;
    for (int t = 0; t < width + ndisp - 1; ++t) {
      const long j = long(width) - 1 - dmin - t;
      rev[t] = r[std::clamp<long>(j, 0, width - 1)];
    }
    hamming_row(cl + size_t(y) * width, rev.data(), width, ndisp, cost + size_t(y) * width * ndisp);
  }, 4);
}

// ------------------------------------------------------------------------------------------------
// Penalties
Penalties make_penalties(int p1, int p2, float p2_gamma) {
  Penalties pen;
  pen.p1 = int16_t(p1);
  for (int g = 0; g < 256; ++g) {
    int v = p2;
    if (p2_gamma > 0.f) {
      v = int(std::lround(double(p2) * p2_gamma / (double(p2_gamma) + g)));
      v = std::max(v, p1 + 1);
    }
    pen.p2_table[g] = int16_t(v);
  }
  return pen;
}

// ------------------------------------------------------------------------------------------------
// Path aggregation
namespace {


// L_r(p, d) = C(p, d) + min(L(q, d), L(q, d +- 1) + P1, min_k L(q, k) + P2) - min_k L(q, k), q = p - r.
// T = int16_t, or uint8_t when every value fits (PassState::narrow): then mn_prev + p2 is clamped to 255,
// which changes nothing since every real path cost is <= 255 - p1.
// The recurrence for one disparity d: l = L(q, .) (l[-1] and l[D] are sentinels), base = min_k L(q, k) + P2
// (clamped), mn_prev = min_k L(q, k), cd = C(p, d).
template <class T>
HOLOSCENE_INLINE T path_cost(const T* __restrict l, int d, T tp1, T base, T mn_prev, T cd) {
  const T nb = T(std::min(l[d - 1], l[d + 1]) + tp1);
  const T v = std::min(std::min(l[d], nb), base);
  return T(v - mn_prev + cd);
}

template <class T, bool kAdd>
HOLOSCENE_INLINE int path_update(const T* __restrict lp, int mn_prev, const uint8_t* __restrict c, int nd, int p1,
                                 int p2, T* __restrict lo, int16_t* __restrict acc) {
  const T base = T(std::min(mn_prev + p2, int(std::numeric_limits<T>::max())));
  const T tp1 = T(p1), tmn = T(mn_prev);
  T mn = std::numeric_limits<T>::max();
  for (int d = 0; d < nd; ++d) {
    const T v = path_cost(lp, d, tp1, base, tmn, T(c[d]));
    lo[d] = v;
    acc[d] = kAdd ? int16_t(acc[d] + v) : int16_t(v);
    mn = std::min(mn, v);
  }
  return mn;
}

template <class T, bool kAdd>
HOLOSCENE_INLINE int path_start(const uint8_t* __restrict c, int nd, T* __restrict lo, int16_t* __restrict acc) {
  T mn = std::numeric_limits<T>::max();
  for (int d = 0; d < nd; ++d) {
    const T v = T(c[d]);
    lo[d] = v;
    acc[d] = kAdd ? int16_t(acc[d] + v) : int16_t(v);
    mn = std::min(mn, v);
  }
  return mn;
}

template <class T>
HOLOSCENE_INLINE T* row_buffer(PassState& st, int k, int b);
template <>
HOLOSCENE_INLINE int16_t* row_buffer<int16_t>(PassState& st, int k, int b) { return st.rowbuf[k][b].data(); }
template <>
HOLOSCENE_INLINE uint8_t* row_buffer<uint8_t>(PassState& st, int k, int b) { return st.rowbuf8[k][b].data(); }
template <class T>
HOLOSCENE_INLINE T* h_buffer(PassState& st, int b);
template <>
HOLOSCENE_INLINE int16_t* h_buffer<int16_t>(PassState& st, int b) { return st.hbuf[b].data(); }
template <>
HOLOSCENE_INLINE uint8_t* h_buffer<uint8_t>(PassState& st, int b) { return st.hbuf8[b].data(); }

// One row of a pass; kAdd: the first direction also adds to srow (else it overwrites srow).
template <class T, bool kAdd>
HOLOSCENE_INLINE void pass_row_impl(PassState& st, int y, const uint8_t* crow, int16_t* srow) {
  const int W = st.W, D = st.D, Ds = st.Ds, s = st.sign;
  const unsigned mask = st.mask;
  const bool first = !st.started;
  st.started = true;
  const int pb = st.cur ^ 1, cb = st.cur;  // previous-row / current-row buffer index
  const uint8_t* irow = st.img + size_t(y) * W;
  const uint8_t* iprev = first ? nullptr : st.img + size_t(y - s) * W;
  const int p1 = st.pen.p1;
  const int16_t* p2t = st.pen.p2_table;
  int hb = 0;
  int hmin = 0;
  // predecessor column offsets of the row directions (diag, vert, anti)
  const int qoff[3] = {-s, 0, s};
  T* rb_prev[3] = {nullptr, nullptr, nullptr};
  T* rb_cur[3] = {nullptr, nullptr, nullptr};
  for (int k = 0; k < 3; ++k)
    if (mask & (2u << k)) rb_prev[k] = row_buffer<T>(st, k, pb), rb_cur[k] = row_buffer<T>(st, k, cb);
  for (int i = 0; i < W; ++i) {
    const int x = s > 0 ? i : W - 1 - i;
    const uint8_t* c = crow + size_t(x) * D;
    int16_t* acc = srow + size_t(x) * D;
    const int ip = irow[x];
    bool add = kAdd;
    if (mask & 1u) {
      T* lo = h_buffer<T>(st, hb ^ 1) + 1;
      if (i == 0) {
        hmin = add ? path_start<T, true>(c, D, lo, acc) : path_start<T, false>(c, D, lo, acc);
      } else {
        const int g = std::abs(ip - int(irow[x - s]));
        const T* lp = h_buffer<T>(st, hb) + 1;
        hmin = add ? path_update<T, true>(lp, hmin, c, D, p1, p2t[g], lo, acc)
                   : path_update<T, false>(lp, hmin, c, D, p1, p2t[g], lo, acc);
      }
      hb ^= 1;
      add = true;
    }
    for (int k = 0; k < 3; ++k) {
      if (!(mask & (2u << k))) continue;
      T* lo = rb_cur[k] + size_t(x) * Ds + 1;
      const int xq = x + qoff[k];
      int mn;
      if (first || xq < 0 || xq >= W) {
        mn = add ? path_start<T, true>(c, D, lo, acc) : path_start<T, false>(c, D, lo, acc);
      } else {
        const int g = std::abs(ip - int(iprev[xq]));
        const T* lp = rb_prev[k] + size_t(xq) * Ds + 1;
        const int mp = st.rowmin[k][pb][xq];
        mn = add ? path_update<T, true>(lp, mp, c, D, p1, p2t[g], lo, acc)
                 : path_update<T, false>(lp, mp, c, D, p1, p2t[g], lo, acc);
      }
      st.rowmin[k][cb][x] = int16_t(mn);
      add = true;
    }
    if (!add)
      for (int d = 0; d < D; ++d) acc[d] = 0;
  }
  st.cur ^= 1;
}

// All directions of the pass (kDirs: local bits, 0xF = 8-path mode, 0x5 = 4-path mode) in one loop over d,
// so S is loaded and stored once per pixel. A path that starts at p uses an all-zero predecessor with
// minimum 0, which gives exactly L = C.
constexpr int kPrefetchPixels = 12;

template <class T, bool kAdd, unsigned kDirs>
HOLOSCENE_INLINE void pass_row_fused(PassState& st, int y, const uint8_t* crow, const int16_t* sin,
                                    int16_t* srow, T* zeros) {
  constexpr bool kH = kDirs & 1u, kA = kDirs & 2u, kV = kDirs & 4u, kB = kDirs & 8u;
  const int W = st.W, D = st.D, Ds = st.Ds, s = st.sign;
  const bool first = !st.started;
  st.started = true;
  const int pb = st.cur ^ 1, cb = st.cur;
  const uint8_t* irow = st.img + size_t(y) * W;
  const uint8_t* iprev = first ? irow : st.img + size_t(y - s) * W;
  const T tp1 = T(st.pen.p1);
  const int16_t* p2t = st.pen.p2_table;
  constexpr int kMax = std::numeric_limits<T>::max();
  T* zp = zeros + 1;
  T *pA = nullptr, *cA = nullptr, *pV = nullptr, *cV = nullptr, *pB = nullptr, *cB = nullptr;
  int16_t *mA = nullptr, *nA = nullptr, *mV = nullptr, *nV = nullptr, *mB = nullptr, *nB = nullptr;
  if (kA) pA = row_buffer<T>(st, 0, pb), cA = row_buffer<T>(st, 0, cb), mA = st.rowmin[0][pb].data(), nA = st.rowmin[0][cb].data();
  if (kV) pV = row_buffer<T>(st, 1, pb), cV = row_buffer<T>(st, 1, cb), mV = st.rowmin[1][pb].data(), nV = st.rowmin[1][cb].data();
  if (kB) pB = row_buffer<T>(st, 2, pb), cB = row_buffer<T>(st, 2, cb), mB = st.rowmin[2][pb].data(), nB = st.rowmin[2][cb].data();
  int hb = 0;
  int hmin = 0;
  for (int i = 0; i < W; ++i) {
    const int x = s > 0 ? i : W - 1 - i;
    const uint8_t* __restrict c = crow + size_t(x) * D;
    const int16_t* prev = kAdd ? sin + size_t(x) * D : nullptr;  // may alias acc (in place)
    int16_t* acc = srow + size_t(x) * D;
    if (kAdd) {
      // the other pass's sums come from DRAM: prefetch them a few pixels ahead in scan order
      const int xp = x + s * kPrefetchPixels;
      if (xp >= 0 && xp < W) {
        const char* pf = reinterpret_cast<const char*>(sin + size_t(xp) * D);
        for (int b = 0; b < 2 * D; b += 64) __builtin_prefetch(pf + b, 0, 0);
      }
    }
    const int ip = irow[x];
    // predecessors
    const T* __restrict lH = zp;
    T* __restrict oH = zp;
    int mnH = 0, bH = kMax;
    if (kH) {
      oH = h_buffer<T>(st, hb ^ 1) + 1;
      if (i > 0) {
        lH = h_buffer<T>(st, hb) + 1;
        mnH = hmin;
        bH = std::min(mnH + p2t[std::abs(ip - int(irow[x - s]))], kMax);
      }
    }
    const T* __restrict lA = zp;
    const T* __restrict lV = zp;
    const T* __restrict lB = zp;
    T* __restrict oA = zp;
    T* __restrict oV = zp;
    T* __restrict oB = zp;
    int mnA = 0, mnV = 0, mnB = 0, bA = kMax, bV = kMax, bB = kMax;
    if (kA) {
      oA = cA + size_t(x) * Ds + 1;
      const int xq = x - s;
      if (!first && xq >= 0 && xq < W) {
        lA = pA + size_t(xq) * Ds + 1;
        mnA = mA[xq];
        bA = std::min(mnA + p2t[std::abs(ip - int(iprev[xq]))], kMax);
      }
    }
    if (kV) {
      oV = cV + size_t(x) * Ds + 1;
      if (!first) {
        lV = pV + size_t(x) * Ds + 1;
        mnV = mV[x];
        bV = std::min(mnV + p2t[std::abs(ip - int(iprev[x]))], kMax);
      }
    }
    if (kB) {
      oB = cB + size_t(x) * Ds + 1;
      const int xq = x + s;
      if (!first && xq >= 0 && xq < W) {
        lB = pB + size_t(xq) * Ds + 1;
        mnB = mB[xq];
        bB = std::min(mnB + p2t[std::abs(ip - int(iprev[xq]))], kMax);
      }
    }
    const T tmH = T(mnH), tmA = T(mnA), tmV = T(mnV), tmB = T(mnB);
    const T tbH = T(bH), tbA = T(bA), tbV = T(bV), tbB = T(bB);
    T minH = T(kMax), minA = T(kMax), minV = T(kMax), minB = T(kMax);
#pragma GCC ivdep
    for (int d = 0; d < D; ++d) {
      const T cd = T(c[d]);
      int16_t a = kAdd ? prev[d] : int16_t(0);
      if (kH) {
        const T v = path_cost(lH, d, tp1, tbH, tmH, cd);
        oH[d] = v;
        a = int16_t(a + v);
        minH = std::min(minH, v);
      }
      if (kA) {
        const T v = path_cost(lA, d, tp1, tbA, tmA, cd);
        oA[d] = v;
        a = int16_t(a + v);
        minA = std::min(minA, v);
      }
      if (kV) {
        const T v = path_cost(lV, d, tp1, tbV, tmV, cd);
        oV[d] = v;
        a = int16_t(a + v);
        minV = std::min(minV, v);
      }
      if (kB) {
        const T v = path_cost(lB, d, tp1, tbB, tmB, cd);
        oB[d] = v;
        a = int16_t(a + v);
        minB = std::min(minB, v);
      }
      acc[d] = a;
    }
    if (kH) hmin = minH, hb ^= 1;
    if (kA) nA[x] = minA;
    if (kV) nV[x] = minV;
    if (kB) nB[x] = minB;
  }
  st.cur ^= 1;
}

template <class T>
HOLOSCENE_INLINE void pass_row_dispatch(PassState& st, int y, const uint8_t* crow, const int16_t* sin,
                                        int16_t* sout, T* zeros) {
  if (st.mask == 0xFu) {
    if (sin)
      pass_row_fused<T, true, 0xFu>(st, y, crow, sin, sout, zeros);
    else
      pass_row_fused<T, false, 0xFu>(st, y, crow, sin, sout, zeros);
  } else if (st.mask == 0x5u) {
    if (sin)
      pass_row_fused<T, true, 0x5u>(st, y, crow, sin, sout, zeros);
    else
      pass_row_fused<T, false, 0x5u>(st, y, crow, sin, sout, zeros);
  } else if (sin) {
    if (sin != sout) std::memcpy(sout, sin, sizeof(int16_t) * size_t(st.W) * st.D);
    pass_row_impl<T, true>(st, y, crow, sout);
  } else {
    pass_row_impl<T, false>(st, y, crow, sout);
  }
}

}  // namespace

HOLOSCENE_CLONES
void pass_row_wide(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout) {
  pass_row_dispatch<int16_t>(st, y, crow, sin, sout, st.zeros.data());
}

HOLOSCENE_CLONES
void pass_row_narrow(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout) {
  pass_row_dispatch<uint8_t>(st, y, crow, sin, sout, st.zeros8.data());
}

// ------------------------------------------------------------------------------------------------
#if HOLOSCENE_X86_KERNELS
// Hand-written AVX-512BW variant of pass_row_fused for uint8 path costs: same arithmetic, but the four
// per-pixel minimum reductions (a third of the auto-vectorised loop's time) are done jointly.
#define HOLOSCENE_AVX512_AGG __attribute__((target("avx512f,avx512bw,avx512vl,avx2,bmi,bmi2,popcnt")))

namespace {

HOLOSCENE_AVX512_AGG inline __mmask64 lanes64(int n) {
  return n >= 64 ? ~__mmask64(0) : ((__mmask64(1) << n) - 1);
}

// Minima of the 64 u8 lanes of a, b, c, d -> out[0..3].
HOLOSCENE_AVX512_AGG inline void hmin4_epu8(__m512i a, __m512i b, __m512i c, __m512i d, int* out) {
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

// One direction on one 64-lane chunk: returns the new path costs (masked-out lanes: 0xFF).
HOLOSCENE_AVX512_AGG inline __m512i path_chunk(const uint8_t* l, uint8_t* o, __mmask64 m, __m512i cd, __m512i p1v,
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

// kStream (only with !kAdd): srow is 64-byte aligned and D % 32 == 0, so every int16 chunk of the sums is a
// whole cache line, written with non-temporal stores (straight to the volume, no read-for-ownership).
// kRegH (D <= 64): the horizontal path's previous vector stays in a register, its d -+ 1 neighbours made by
// lane shifts (sentinels as in the buffer: 0 at a path's start, big8 after), instead of reloading at +-1
// byte the vector just stored (a store-forwarding stall on the row's serial dependency chain).
// kWta (only with kAdd and kRegH, D <= 64): the winner-take-all of wta_row_avx512 is done on the sums still in
// registers (srow is not written): disp gets the row's disparities, work (see pass_row_wta) the left-right
// bookkeeping, which follows the scan order (first minimal k on ties either way).
template <bool kAdd, bool kDiag, bool kStream = false, bool kRegH = false, bool kWta = false>
HOLOSCENE_AVX512_AGG void pass_row_u8_avx512_impl(PassState& st, int y, const uint8_t* crow, const int16_t* sin,
                                                  int16_t* srow, const WtaParams* wp = nullptr,
                                                  float* disp = nullptr, int16_t* work = nullptr) {
  static_assert(!kWta || (kAdd && kRegH && !kStream), "kWta needs kAdd and kRegH");
  const int W = st.W, D = st.D, Ds = st.Ds, s = st.sign;
  // winner-take-all state (kWta)
  const float wnan = std::numeric_limits<float>::quiet_NaN();
  const __m512i wbig = _mm512_set1_epi16(SHRT_MAX);
  const __m512i wiota = _mm512_set_epi16(31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 14,
                                         13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
  const __m512i wiota32 = _mm512_add_epi16(wiota, _mm512_set1_epi16(32));
  int16_t *mr = nullptr, *ir = nullptr, *best = nullptr;
  int wdmin = 0, wuniq = 0, wlr = -1;
  bool wsub = false;
  if (kWta) {
    mr = work + kWtaPad;
    ir = mr + W + kWtaPad;
    best = ir + W + kWtaPad;
    for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
    wdmin = wp->dmin, wuniq = wp->uniqueness, wlr = wp->lr_max_diff, wsub = wp->subpixel;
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
  uint8_t* pV = st.rowbuf8[1][pb].data();
  uint8_t* cV = st.rowbuf8[1][cb].data();
  int16_t* mV = st.rowmin[1][pb].data();
  int16_t* nV = st.rowmin[1][cb].data();
  if (kDiag) {
    pA = st.rowbuf8[0][pb].data(), cA = st.rowbuf8[0][cb].data();
    mA = st.rowmin[0][pb].data(), nA = st.rowmin[0][cb].data();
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
      const int xp = x + s * kPrefetchPixels;
      if (xp >= 0 && xp < W) {
        const char* pf = reinterpret_cast<const char*>(sin + size_t(xp) * D);
        for (int b = 0; b < 2 * D; b += 64) _mm_prefetch(pf + b, _MM_HINT_NTA);
      }
    }
    const int ip = irow[x];
    // horizontal
    uint8_t* oH = st.hbuf8[hb ^ 1].data() + 1;
    const uint8_t* lH = zp;
    int mnH = 0, bH = 255;
    if (i > 0) {
      lH = st.hbuf8[hb].data() + 1;
      mnH = hmin;
      bH = std::min(mnH + p2t[std::abs(ip - int(irow[x - s]))], 255);
    }
    // vertical
    uint8_t* oV = cV + size_t(x) * Ds + 1;
    const uint8_t* lV = zp;
    int mnV = 0, bV = 255;
    if (!first) {
      lV = pV + size_t(x) * Ds + 1;
      mnV = mV[x];
      bV = std::min(mnV + p2t[std::abs(ip - int(iprev[x]))], 255);
    }
    // diagonals
    uint8_t *oA = zp, *oB = zp;
    const uint8_t *lA = zp, *lB = zp;
    int mnA = 0, bA = 255, mnB = 0, bB = 255;
    if (kDiag) {
      oA = cA + size_t(x) * Ds + 1;
      oB = cB + size_t(x) * Ds + 1;
      const int xa = x - s, xb = x + s;
      if (!first && xa >= 0 && xa < W) {
        lA = pA + size_t(xa) * Ds + 1;
        mnA = mA[xa];
        bA = std::min(mnA + p2t[std::abs(ip - int(iprev[xa]))], 255);
      }
      if (!first && xb >= 0 && xb < W) {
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
    for (int d = 0; d < D; d += 64) {
      const __mmask64 m = lanes64(D - d);
      const __m512i cd = _mm512_maskz_loadu_epi8(m, c + d);
      __m512i vH;
      if (kRegH) {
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
      const __m512i vV = path_chunk(lV + d, oV + d, m, cd, p1v, bVv, mVv);
      minH = _mm512_mask_min_epu8(minH, m, minH, vH);
      minV = _mm512_mask_min_epu8(minV, m, minV, vV);
      // widen and sum into int16
      __m512i s0 = _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_castsi512_si256(vH)),
                                    _mm512_cvtepu8_epi16(_mm512_castsi512_si256(vV)));
      __m512i s1 = _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vH, 1)),
                                    _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vV, 1)));
      if (kDiag) {
        const __m512i vA = path_chunk(lA + d, oA + d, m, cd, p1v, bAv, mAv);
        const __m512i vB = path_chunk(lB + d, oB + d, m, cd, p1v, bBv, mBv);
        minA = _mm512_mask_min_epu8(minA, m, minA, vA);
        minB = _mm512_mask_min_epu8(minB, m, minB, vB);
        s0 = _mm512_add_epi16(s0, _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_castsi512_si256(vA)),
                                                   _mm512_cvtepu8_epi16(_mm512_castsi512_si256(vB))));
        s1 = _mm512_add_epi16(s1, _mm512_add_epi16(_mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vA, 1)),
                                                   _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64(vB, 1))));
      }
      const int n = std::min(64, D - d);
      const __mmask32 m0 = n >= 32 ? ~__mmask32(0) : __mmask32((1u << n) - 1u);
      const __mmask32 m1 = n >= 64 ? ~__mmask32(0) : (n <= 32 ? __mmask32(0) : __mmask32((1u << (n - 32)) - 1u));
      if (kAdd) {
        s0 = _mm512_add_epi16(s0, _mm512_maskz_loadu_epi16(m0, prev + d));
        s1 = _mm512_add_epi16(s1, _mm512_maskz_loadu_epi16(m1, prev + d + 32));
      }
      if (kWta) {
        // as wta_row_avx512 (D <= 64), lanes >= D set to SHRT_MAX
        const __m512i v0 = _mm512_mask_mov_epi16(wbig, m0, s0);
        const __m512i v1 = _mm512_mask_mov_epi16(wbig, m1, s1);
        const __m512i mm = _mm512_min_epi16(v0, v1);
        const __m256i h = _mm256_min_epi16(_mm512_castsi512_si256(mm), _mm512_extracti64x4_epi64(mm, 1));
        const __m128i g = _mm_min_epi16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
        const int16_t mn = int16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(g)) & 0xFFFF);
        const __m512i mv = _mm512_set1_epi16(mn);
        const uint64_t eq = uint64_t(_mm512_mask_cmpeq_epi16_mask(m0, v0, mv)) |
                            (uint64_t(_mm512_mask_cmpeq_epi16_mask(m1, v1, mv)) << 32);
        const int b = eq ? int(__builtin_ctzll(eq)) : 0;
        if (wlr >= 0) {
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
        bool ok = true;
        if (wuniq > 0 && mn > 0) {
          const int thr = (int(mn) * 100 - 1) / (100 - wuniq);
          const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
          const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
          const __mmask32 near0 = _mm512_cmpgt_epi16_mask(wiota, lo) & _mm512_cmpgt_epi16_mask(hi, wiota);
          const __mmask32 near1 = _mm512_cmpgt_epi16_mask(wiota32, lo) & _mm512_cmpgt_epi16_mask(hi, wiota32);
          ok = (_mm512_mask_cmple_epi16_mask(m0 & __mmask32(~near0), v0, tv) |
                _mm512_mask_cmple_epi16_mask(m1 & __mmask32(~near1), v1, tv)) == 0;
        }
        if (ok) {
          float off = 0.f;
          if (wsub && b > 0 && b < D - 1) {
            // S[b - 1], S[b], S[b + 1] picked from the two vectors
            const __m512i idx = _mm512_add_epi16(_mm512_set1_epi16(int16_t(b - 1)), wiota);
            const __m128i t = _mm512_castsi512_si128(_mm512_permutex2var_epi16(v0, idx, v1));
            off = parabola_offset(int16_t(_mm_extract_epi16(t, 0)), int16_t(_mm_extract_epi16(t, 1)),
                                  int16_t(_mm_extract_epi16(t, 2)));
          }
          disp[x] = float(wdmin + b) + off;
          best[x] = int16_t(b);
        } else {
          disp[x] = wnan;
          best[x] = -1;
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
    int mins[4];
    hmin4_epu8(minH, minV, minA, minB, mins);
    hmin = mins[0];
    hb ^= 1;
    nV[x] = int16_t(mins[1]);
    if (kDiag) {
      nA[x] = int16_t(mins[2]);
      nB[x] = int16_t(mins[3]);
    }
  }
  st.cur ^= 1;
  if (kWta && wlr >= 0)
    for (int x = 0; x < W; ++x) {
      const int b = best[x];
      if (b < 0) continue;
      const int xr = x - wdmin - b;
      if (xr >= 0 && xr < W && std::abs(int(ir[W - 1 - xr]) - b) > wlr) disp[x] = wnan;
    }
}

}  // namespace

bool pass_row_u8_avx512(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout) {
  if (!cpu_has_avx512() || !st.narrow || st.disable_avx512 || (st.mask != 0xFu && st.mask != 0x5u)) return false;
  const bool diag = st.mask == 0xFu;
  const bool reg = st.D <= 64;
  if (sin) {
    if (diag)
      reg ? pass_row_u8_avx512_impl<true, true, false, true>(st, y, crow, sin, sout)
          : pass_row_u8_avx512_impl<true, true>(st, y, crow, sin, sout);
    else
      reg ? pass_row_u8_avx512_impl<true, false, false, true>(st, y, crow, sin, sout)
          : pass_row_u8_avx512_impl<true, false>(st, y, crow, sin, sout);
  } else {
    if (diag)
      reg ? pass_row_u8_avx512_impl<false, true, false, true>(st, y, crow, sin, sout)
          : pass_row_u8_avx512_impl<false, true>(st, y, crow, sin, sout);
    else
      reg ? pass_row_u8_avx512_impl<false, false, false, true>(st, y, crow, sin, sout)
          : pass_row_u8_avx512_impl<false, false>(st, y, crow, sin, sout);
  }
  return true;
}
#else
bool pass_row_u8_avx512(PassState&, int, const uint8_t*, const int16_t*, int16_t*) { return false; }
#endif

namespace {

#if HOLOSCENE_X86_KERNELS
bool avx512_pass_applies(const PassState& st) {
  return cpu_has_avx512() && st.narrow && !st.disable_avx512 && (st.mask == 0xFu || st.mask == 0x5u);
}
#endif

const uint8_t* row_costs(PassState& st, int y) {
  const uint8_t* crow;
  if (st.cost) {
    crow = st.cost + size_t(y) * st.W * st.D;
  } else {
    // Matching costs of row y from the census images, computed here so they stay in cache.
    const int W = st.W, D = st.D;
    const uint64_t* r = st.census_right + size_t(y) * W;
    uint64_t* rev = st.rev.data();
    for (int t = 0; t < W + D - 1; ++t) {
      const long j = long(W) - 1 - st.dmin - t;
      rev[t] = r[std::clamp<long>(j, 0, W - 1)];
    }
    hamming_row(st.census_left + size_t(y) * W, rev, W, D, st.costrow.data());
    crow = st.costrow.data();
  }
  return crow;
}

}  // namespace

bool pass_row_stream(PassState& st, int y, int16_t* dst) {
#if HOLOSCENE_X86_KERNELS
  if (!avx512_pass_applies(st) || st.D % 32 != 0 || (reinterpret_cast<uintptr_t>(dst) & 63u)) return false;
  const uint8_t* crow = row_costs(st, y);
  const bool reg = st.D <= 64;
  if (st.mask == 0xFu)
    reg ? pass_row_u8_avx512_impl<false, true, true, true>(st, y, crow, nullptr, dst)
        : pass_row_u8_avx512_impl<false, true, true>(st, y, crow, nullptr, dst);
  else
    reg ? pass_row_u8_avx512_impl<false, false, true, true>(st, y, crow, nullptr, dst)
        : pass_row_u8_avx512_impl<false, false, true>(st, y, crow, nullptr, dst);
  return true;
#else
  (void)st, (void)y, (void)dst;
  return false;
#endif
}

bool pass_row_wta(PassState& st, int y, const int16_t* sin, const WtaParams& p, float* disp, int16_t* work) {
#if HOLOSCENE_X86_KERNELS
  if (!avx512_pass_applies(st) || st.D > 64) return false;
  const uint8_t* crow = row_costs(st, y);
  if (st.mask == 0xFu)
    pass_row_u8_avx512_impl<true, true, false, true, true>(st, y, crow, sin, nullptr, &p, disp, work);
  else
    pass_row_u8_avx512_impl<true, false, false, true, true>(st, y, crow, sin, nullptr, &p, disp, work);
  return true;
#else
  (void)st, (void)y, (void)sin, (void)p, (void)disp, (void)work;
  return false;
#endif
}

void pass_row(PassState& st, int y, const int16_t* sin, int16_t* sout) {
  const uint8_t* crow = row_costs(st, y);
  if (pass_row_u8_avx512(st, y, crow, sin, sout)) return;
  if (st.narrow)
    pass_row_narrow(st, y, crow, sin, sout);
  else
    pass_row_wide(st, y, crow, sin, sout);
}

void stream_copy(const int16_t* src, int16_t* dst, size_t n) {
#if !HOLOSCENE_X86_KERNELS
  std::memcpy(dst, src, n * sizeof(int16_t));
#else
  size_t i = 0;
  while (i < n && (reinterpret_cast<uintptr_t>(dst + i) & 15u)) {
    dst[i] = src[i];
    ++i;
  }
  for (; i + 8 <= n; i += 8)
    _mm_stream_si128(reinterpret_cast<__m128i*>(dst + i), _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i)));
  for (; i < n; ++i) dst[i] = src[i];
#endif
}

#if HOLOSCENE_X86_KERNELS
void stream_fence() { _mm_sfence(); }
#else
void stream_fence() { std::atomic_thread_fence(std::memory_order_seq_cst); }
#endif

std::vector<int16_t> aggregate(const uint8_t* cost, const uint8_t* img, int width, int height, int ndisp,
                               const Penalties& pen, unsigned dir_mask, int max_cost, bool allow_avx512) {
  std::vector<int16_t> S(size_t(width) * height * ndisp, 0);
  PassState fwd(cost, img, width, height, ndisp, pen, +1, dir_mask & 0xFu, max_cost);
  PassState bwd(cost, img, width, height, ndisp, pen, -1, (dir_mask >> 4) & 0xFu, max_cost);
  fwd.disable_avx512 = bwd.disable_avx512 = !allow_avx512;
  const size_t rs = size_t(width) * ndisp;
  for (int y = 0; y < height; ++y) pass_row(fwd, y, nullptr, S.data() + y * rs);
  for (int y = height - 1; y >= 0; --y) pass_row(bwd, y, S.data() + y * rs, S.data() + y * rs);
  return S;
}

// ------------------------------------------------------------------------------------------------
// Winner-take-all

// Both variants compute exactly the same result; wta_row picks the AVX2 one when the CPU has it.
// Per pixel: best k = first index of the smallest S; uniqueness against the smallest S more than 1 away;
// the right image's best k for pixel xr = x - dmin - k (first k on ties) for the left-right check.
namespace {

HOLOSCENE_INLINE void wta_finish(const int16_t* S, int W, int D, const WtaParams& p, const int16_t* best,
                                 const int16_t* ir, float* disp) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < W; ++x) {
    const int b = best[x];
    if (b < 0) {
      disp[x] = nan;
      continue;
    }
    const int16_t* s = S + size_t(x) * D;
    float off = 0.f;
    if (p.subpixel && b > 0 && b < D - 1) off = parabola_offset(s[b - 1], s[b], s[b + 1]);
    disp[x] = float(p.dmin + b) + off;
    if (p.lr_max_diff >= 0) {
      const int xr = x - p.dmin - b;
      if (xr >= 0 && xr < W && std::abs(int(ir[W - 1 - xr]) - b) > p.lr_max_diff) disp[x] = nan;
    }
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
    best[x] = int16_t(ok ? b : -1);
  }
  wta_finish(S, W, D, p, best, ir, disp);
}

#if HOLOSCENE_X86_KERNELS
__attribute__((target("avx2,bmi,bmi2,popcnt"))) void wta_row_avx2(const int16_t* S, int width, int ndisp,
                                                                    const WtaParams& p, float* disp,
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
    best[x] = int16_t(ok ? b : -1);
  }
  wta_finish(S, W, D, p, best, ir, disp);
}

#define HOLOSCENE_AVX512 __attribute__((target("avx512f,avx512bw,avx512vl,avx2,bmi,bmi2,popcnt")))

// Minimum of 32 non-negative int16 lanes (PHMINPOSUW on the last 8).
HOLOSCENE_AVX512 static inline int16_t hmin_epi16_512(__m512i m) {
  __m256i h = _mm256_min_epi16(_mm512_castsi512_si256(m), _mm512_extracti64x4_epi64(m, 1));
  const __m128i g = _mm_min_epi16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
  return int16_t(_mm_cvtsi128_si32(_mm_minpos_epu16(g)) & 0xFFFF);
}

HOLOSCENE_AVX512 void wta_row_avx512(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp,
                                     int16_t* work) {
  const int W = width, D = ndisp, dmin = p.dmin;
  int16_t* mr = work;
  int16_t* ir = work + W;
  int16_t* best = work + 2 * W;
  for (int i = 0; i < W; ++i) mr[i] = SHRT_MAX, ir[i] = 0;
  const __m512i big = _mm512_set1_epi16(SHRT_MAX);
  const __m512i iota = _mm512_set_epi16(31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 14, 13,
                                        12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
  const __m512i step = _mm512_set1_epi16(32);
  auto lanes = [](int n) -> __mmask32 { return n >= 32 ? __mmask32(0xFFFFFFFFu) : __mmask32((1u << n) - 1u); };
  if (D <= 64) {
    // the same decisions without data-dependent branches: both halves of the vector compared at once
    const __mmask32 L0 = lanes(D), L1 = D > 32 ? lanes(D - 32) : __mmask32(0);
    const __m512i iota32 = _mm512_add_epi16(iota, step);
    for (int x = 0; x < W; ++x) {
      const int16_t* s = S + size_t(x) * D;
      const __m512i v0 = _mm512_mask_loadu_epi16(big, L0, s);
      const __m512i v1 = _mm512_mask_loadu_epi16(big, L1, s + 32);
      const int16_t mn = hmin_epi16_512(_mm512_min_epi16(v0, v1));
      const __m512i mv = _mm512_set1_epi16(mn);
      const uint64_t eq = uint64_t(_mm512_mask_cmpeq_epi16_mask(L0, v0, mv)) |
                          (uint64_t(_mm512_mask_cmpeq_epi16_mask(L1, v1, mv)) << 32);
      const int b = eq ? int(__builtin_ctzll(eq)) : 0;
      if (p.lr_max_diff >= 0) {
        const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
        const int o = W - 1 - x + dmin;
        __m512i kv = _mm512_add_epi16(iota, _mm512_set1_epi16(int16_t(kmin)));
        for (int k = kmin; k <= kmax; k += 32) {
          const __mmask32 lm = lanes(kmax + 1 - k);
          const __m512i sv = _mm512_maskz_loadu_epi16(lm, s + k);
          const __m512i rv = _mm512_maskz_loadu_epi16(lm, mr + o + k);
          const __mmask32 lt = _mm512_mask_cmpgt_epi16_mask(lm, rv, sv);
          _mm512_mask_storeu_epi16(mr + o + k, lt, sv);
          _mm512_mask_storeu_epi16(ir + o + k, lt, kv);
          kv = _mm512_add_epi16(kv, step);
        }
      }
      bool ok = true;
      if (p.uniqueness > 0 && mn > 0) {
        const int thr = (int(mn) * 100 - 1) / (100 - p.uniqueness);
        const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
        const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
        const __mmask32 near0 = _mm512_cmpgt_epi16_mask(iota, lo) & _mm512_cmpgt_epi16_mask(hi, iota);
        const __mmask32 near1 = _mm512_cmpgt_epi16_mask(iota32, lo) & _mm512_cmpgt_epi16_mask(hi, iota32);
        ok = (_mm512_mask_cmple_epi16_mask(L0 & __mmask32(~near0), v0, tv) |
              _mm512_mask_cmple_epi16_mask(L1 & __mmask32(~near1), v1, tv)) == 0;
      }
      best[x] = int16_t(ok ? b : -1);
    }
    wta_finish(S, W, D, p, best, ir, disp);
    return;
  }
  for (int x = 0; x < W; ++x) {
    const int16_t* s = S + size_t(x) * D;
    __m512i m = big;
    for (int d = 0; d < D; d += 32) m = _mm512_min_epi16(m, _mm512_mask_loadu_epi16(big, lanes(D - d), s + d));
    const int16_t mn = hmin_epi16_512(m);
    const __m512i mv = _mm512_set1_epi16(mn);
    int b = 0;
    for (int d = 0; d < D; d += 32) {
      const __mmask32 eq = _mm512_mask_cmpeq_epi16_mask(lanes(D - d), _mm512_mask_loadu_epi16(big, lanes(D - d), s + d), mv);
      if (eq) {
        b = d + int(__builtin_ctz(unsigned(eq)));
        break;
      }
    }
    if (p.lr_max_diff >= 0) {
      const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
      const int o = W - 1 - x + dmin;
      __m512i kv = _mm512_add_epi16(iota, _mm512_set1_epi16(int16_t(kmin)));
      for (int k = kmin; k <= kmax; k += 32) {
        const __mmask32 lm = lanes(kmax + 1 - k);
        const __m512i sv = _mm512_maskz_loadu_epi16(lm, s + k);
        const __m512i rv = _mm512_maskz_loadu_epi16(lm, mr + o + k);
        const __mmask32 lt = _mm512_mask_cmpgt_epi16_mask(lm, rv, sv);
        _mm512_mask_storeu_epi16(mr + o + k, lt, sv);
        _mm512_mask_storeu_epi16(ir + o + k, lt, kv);
        kv = _mm512_add_epi16(kv, step);
      }
    }
    bool ok = true;
    if (p.uniqueness > 0 && mn > 0) {
      // some S[d] with |d - b| > 1 and S[d] * (100 - u) < mn * 100, i.e. S[d] <= thr:
      const int thr = (int(mn) * 100 - 1) / (100 - p.uniqueness);
      const __m512i lo = _mm512_set1_epi16(int16_t(b - 2)), hi = _mm512_set1_epi16(int16_t(b + 2));
      const __m512i tv = _mm512_set1_epi16(int16_t(std::min(thr, 32767)));
      __m512i dv = iota;
      for (int d = 0; d < D && ok; d += 32) {
        const __mmask32 lm = lanes(D - d);
        const __m512i v = _mm512_maskz_loadu_epi16(lm, s + d);
        const __mmask32 near = _mm512_cmpgt_epi16_mask(dv, lo) & _mm512_cmpgt_epi16_mask(hi, dv);
        if (_mm512_mask_cmple_epi16_mask(lm & __mmask32(~near), v, tv)) ok = false;
        dv = _mm512_add_epi16(dv, step);
      }
    }
    best[x] = int16_t(ok ? b : -1);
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

// ------------------------------------------------------------------------------------------------
// Post-processing
SpeckleLabels::SpeckleLabels(float* disp_, int width_, int height_, float max_diff_, int32_t* storage)
    : disp(disp_), width(width_), height(height_), max_diff(max_diff_) {
  const size_t n = size_t(width) * height;
  if (!storage) {
    own.reset(new int32_t[3 * n]);
    storage = own.get();
  }
  label = storage;
  size = storage + n;
  parent = storage + 2 * n;
}

void SpeckleLabels::label_rows(int y0, int y1) {
  // Run-based union-find: a run is a maximal horizontal stretch of valid pixels joined to their left
  // neighbours; its id is the index of its first pixel (unique across bands), label[p] = its run's id.
  // Runs are united through the vertical joins (consecutive joins between the same two runs done once),
  // root = smallest id of the component; then parent[run] = root and size[root] = component size.
  int32_t* par = parent;
  int32_t* lab = label;
  int32_t* sz = size;
  auto find = [par](int32_t p) {
    while (par[p] != p) {
      par[p] = par[par[p]];
      p = par[p];
    }
    return p;
  };
  std::vector<int32_t> runs;
  runs.reserve(size_t(y1 - y0) * 16);
  const float md = max_diff;
  for (int y = y0; y < y1; ++y) {
    const int32_t r = y * width;
    const float* dr = disp + r;
    int32_t* lr = lab + r;
    // runs of the row
    int32_t cur = -1, cnt = 0;
    bool pv = false;  // previous pixel valid
    float dl = 0.f;
    for (int x = 0; x < width; ++x) {
      const float dp = dr[x];
      const bool valid = dp == dp;
      if (valid && !(pv && std::fabs(dl - dp) <= md)) {  // a run starts
        if (cur >= 0) sz[cur] = cnt;
        cur = r + x;
        par[cur] = cur;
        runs.push_back(cur);
        cnt = 0;
      }
      cnt += valid;
      lr[x] = valid ? cur : -1;
      pv = valid;
      dl = dp;
    }
    if (cur >= 0) sz[cur] = cnt;
    if (y == y0) continue;
    // vertical joins with the row above
    const float* du = dr - width;
    const int32_t* lu = lr - width;
    int32_t pa = -1, pb = -1;
    for (int x = 0; x < width; ++x) {
      const int32_t a = lr[x], c = lu[x];
      if (a < 0 || c < 0 || (a == pa && c == pb) || !(std::fabs(du[x] - dr[x]) <= md)) continue;
      pa = a, pb = c;
      const int32_t ra = find(a), rc = find(c);
      if (ra < rc)
        par[rc] = ra;
      else if (rc < ra)
        par[ra] = rc;
    }
  }
  // runs in increasing id order: a root precedes the runs that point to it
  for (const int32_t id : runs) {
    const int32_t rt = find(id);
    par[id] = rt;
    if (rt != id) sz[rt] += sz[id];
  }
}

int32_t SpeckleLabels::root(int32_t id) const {
  while (parent[id] != id) id = parent[id];
  return id;
}

void SpeckleLabels::merge_seam(int y) {
  if (y <= 0 || y >= height) return;
  for (int x = 0; x < width; ++x) {
    const size_t p = size_t(y - 1) * width + x, q = p + width;
    if (label[p] < 0 || label[q] < 0 || std::fabs(disp[p] - disp[q]) > max_diff) continue;
    const int32_t a = root(label[p]), c = root(label[q]);
    if (a == c) continue;
    parent[c] = a;
    size[a] += size[c];
  }
}

void SpeckleLabels::apply_rows(int y0, int y1, int max_size) const {
  int32_t last = -1;
  bool kill = false;
  for (size_t p = size_t(y0) * width; p < size_t(y1) * width; ++p) {
    const int32_t l = label[p];
    if (l < 0) continue;
    if (l != last) last = l, kill = size[root(l)] < max_size;
    if (kill) disp[p] = std::numeric_limits<float>::quiet_NaN();
  }
}

void filter_speckles(float* disp, int width, int height, int max_size, float max_diff) {
  if (max_size <= 0) return;
  SpeckleLabels sl(disp, width, height, max_diff);
  sl.label_rows(0, height);
  sl.apply_rows(0, height, max_size);
}

namespace {

HOLOSCENE_INLINE void sort2(float& a, float& b) {
  const float t = std::min(a, b);
  b = std::max(a, b);
  a = t;
}

// Median of the valid values of each 3x3 window of row y, x in [1, W - 1) (Devillard's opt_med9 exchange
// network). The k NaNs of a window become ceil(k / 2) times +inf and floor(k / 2) times -inf, so the median of
// the 9 is exactly the element n / 2 of the n = 9 - k valid values sorted (the centre must be valid).
HOLOSCENE_CLONES
void median9_row(const float* r0, const float* r1, const float* r2, int width, float* med) {
  const float inf = std::numeric_limits<float>::infinity();
  for (int x = 1; x + 1 < width; ++x) {
    float p[9] = {r0[x - 1], r0[x], r0[x + 1], r1[x - 1], r1[x], r1[x + 1], r2[x - 1], r2[x], r2[x + 1]};
    bool odd = false;
    for (int j = 0; j < 9; ++j) {
      const bool nan = p[j] != p[j];
      p[j] = nan ? (odd ? -inf : inf) : p[j];
      odd = odd != nan;
    }
    float p0 = p[0], p1 = p[1], p2 = p[2], p3 = p[3], p4 = p[4], p5 = p[5], p6 = p[6], p7 = p[7], p8 = p[8];
    sort2(p1, p2); sort2(p4, p5); sort2(p7, p8); sort2(p0, p1); sort2(p3, p4); sort2(p6, p7);
    sort2(p1, p2); sort2(p4, p5); sort2(p7, p8); sort2(p0, p3); sort2(p5, p8); sort2(p4, p7);
    sort2(p3, p6); sort2(p1, p4); sort2(p2, p5); sort2(p4, p7); sort2(p4, p2); sort2(p6, p4);
    sort2(p4, p2);
    med[x] = p4;
  }
}

}  // namespace

void median_rows(const float* disp, float* out, int width, int height, int ksize, const uint8_t* mask, int y0,
                 int y1) {
  const int r = ksize / 2;
  std::vector<float> med(width);
  for (int y = y0; y < y1; ++y) {
    const bool fast = ksize == 3 && y > 0 && y + 1 < height && width >= 3;
    if (fast)
      median9_row(disp + size_t(y - 1) * width, disp + size_t(y) * width, disp + size_t(y + 1) * width, width,
                  med.data());
    float v[25];
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      out[p] = disp[p];
      if (std::isnan(disp[p]) || (mask && !mask[p])) continue;
      if (fast && x > 0 && x + 1 < width) {
        out[p] = med[x];
        continue;
      }
      int n = 0;
      for (int yy = std::max(0, y - r); yy <= std::min(height - 1, y + r); ++yy)
        for (int xx = std::max(0, x - r); xx <= std::min(width - 1, x + r); ++xx) {
          const float d = disp[size_t(yy) * width + xx];
          if (!std::isnan(d)) v[n++] = d;
        }
      std::nth_element(v, v + n / 2, v + n);
      out[p] = v[n / 2];
    }
  }
}

void median_valid(float* disp, int width, int height, int ksize, const uint8_t* mask) {
  if (ksize <= 1) return;
  std::vector<float> out(size_t(width) * height);
  const int chunk = 16;
  holoscene::detail::parallel_for(0, (height + chunk - 1) / chunk, [&](int c) {
    median_rows(disp, out.data(), width, height, ksize, mask, c * chunk, std::min(height, (c + 1) * chunk));
  });
  std::copy(out.begin(), out.end(), disp);
}

// Hole filling in stages so that two threads can share it (see FillState in the header).
FillState::FillState(float* disp_, int width_, int height_, float fallback_)
    : disp(disp_), width(width_), height(height_), fallback(fallback_), hole(size_t(width_) * height_),
      row_start(size_t(height_) + 1, 0) {}

void FillState::mark_rows(int y0, int y1) {
  for (int y = y0; y < y1; ++y) {
    int c = 0;
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      const uint8_t h = std::isnan(disp[p]) ? 1 : 0;
      hole[p] = h;
      c += h;
    }
    row_start[y + 1] = c;  // count, turned into offsets by prepare()
  }
}

void FillState::prepare() {
  row_start[0] = 0;
  for (int y = 0; y < height; ++y) row_start[y + 1] += row_start[y];
  holes = size_t(row_start[height]);
  const size_t n = size_t(width) * height;
  if (holes == n) std::fill(disp, disp + n, fallback);
  if (holes > 0 && holes < n) near.assign(holes * 8, std::numeric_limits<float>::quiet_NaN());
}

bool FillState::active() const { return holes > 0 && holes < size_t(width) * height; }

// For every hole p and direction r: near_r(p) = nearest valid disparity at p - r, p - 2r, ... Only the holes
// store their 8 values; the scans carry one row of state per direction: down = top-down for directions
// 1, 2, 3 (from the row above) plus the horizontal 0 and 4; up = bottom-up for 5, 6, 7.
void FillState::scan(bool down) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int dirs_down[3] = {1, 2, 3}, dirs_up[3] = {5, 6, 7};
  const int* dirs = down ? dirs_down : dirs_up;
  std::vector<float> state[3][2];
  for (int k = 0; k < 3; ++k)
    for (int b = 0; b < 2; ++b) state[k][b].assign(width, nan);
  int cur = 0;
  for (int j = 0; j < height; ++j) {
    const int y = down ? j : height - 1 - j;
    const float* drow = disp + size_t(y) * width;
    const uint8_t* hrow = hole.data() + size_t(y) * width;
    float* nrow = near.data() + size_t(row_start[y]) * 8;
    for (int k = 0; k < 3; ++k) {
      const int dx = kDirDx[dirs[k]];
      const float* prev = state[k][cur ^ 1].data();
      float* st = state[k][cur].data();
      int h = 0;
      for (int x = 0; x < width; ++x) {
        const int xq = x - dx;
        const float from = (j == 0 || xq < 0 || xq >= width) ? nan : prev[xq];
        if (hrow[x]) {
          nrow[size_t(h++) * 8 + dirs[k]] = from;
          st[x] = from;
        } else {
          st[x] = drow[x];
        }
      }
    }
    if (down) {
      float last = nan;
      int h = 0;
      for (int x = 0; x < width; ++x) {
        if (hrow[x])
          nrow[size_t(h++) * 8 + 0] = last;
        else
          last = drow[x];
      }
      last = nan;
      h = row_start[y + 1] - row_start[y];
      for (int x = width - 1; x >= 0; --x) {
        if (hrow[x])
          nrow[size_t(--h) * 8 + 4] = last;
        else
          last = drow[x];
      }
    }
    cur ^= 1;
  }
}

void FillState::combine_rows(int y0, int y1) {
  for (int y = y0; y < y1; ++y) {
    const float* nrow = near.data() + size_t(row_start[y]) * 8;
    int h = 0;
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      if (!hole[p]) continue;
      float v[8];
      int m = 0;
      for (int r = 0; r < 8; ++r) {
        const float d = nrow[size_t(h) * 8 + r];
        if (!std::isnan(d)) v[m++] = d;
      }
      ++h;
      if (m == 0) {  // no valid pixel along the 8 directions: sweep() below
        unreached.store(true);
        continue;
      }
      std::sort(v, v + m);
      disp[p] = v[m >= 2 ? 1 : 0];  // second lowest: background, robust to one outlier
    }
  }
}

void FillState::sweep() {
  const size_t n = size_t(width) * height;
  // Pixels that see no valid pixel along any of the 8 directions: grow from the filled neighbours.
  for (int it = 0; it < 4; ++it) {
    bool left = false;
    for (size_t p = 0; p < n && !left; ++p) left = std::isnan(disp[p]);
    if (!left) break;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const size_t p = size_t(y) * width + x;
        if (!std::isnan(disp[p])) continue;
        for (int r = 0; r < 8; ++r) {
          const int xq = x - kDirDx[r], yq = y - kDirDy[r];
          if (xq < 0 || xq >= width || yq < 0 || yq >= height) continue;
          const float d = disp[size_t(yq) * width + xq];
          if (!std::isnan(d)) {
            disp[p] = d;
            break;
          }
        }
      }
  }
  for (size_t p = 0; p < n; ++p)
    if (std::isnan(disp[p])) disp[p] = fallback;
}

void FillState::median_rows_filled(int y0, int y1) {
  median_rows(disp, dst ? dst : out.data(), width, height, 3, hole.data(), y0, y1);
}

void FillState::copy_back_rows(int y0, int y1) {
  std::copy(out.begin() + size_t(y0) * width, out.begin() + size_t(y1) * width, disp + size_t(y0) * width);
}

void fill_holes(float* disp, int width, int height, float fallback) {
  FillState fs(disp, width, height, fallback);
  fs.out.resize(size_t(width) * height);
  fs.mark_rows(0, height);
  fs.prepare();
  if (!fs.active()) return;
  fs.scan(true);
  fs.scan(false);
  fs.combine_rows(0, height);
  if (fs.unreached.load()) fs.sweep();
  fs.median_rows_filled(0, height);
  fs.copy_back_rows(0, height);
}

}  // namespace holoscene::stereo::detail
