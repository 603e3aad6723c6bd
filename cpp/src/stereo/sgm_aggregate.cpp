// SGM kernels: path aggregation, portable (auto-vectorised, target_clones) kernels and their dispatch.
// The hand-written AVX-512 kernel is in sgm_aggregate_avx512.cpp.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <atomic>

#include "sgm_simd.hpp"

namespace holoscene::stereo::detail {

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
    // The four directions are written out on purpose: one loop body GCC vectorises with every path's state
    // in registers (no per-direction helper or array of states).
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

const uint8_t* row_costs(PassState& st, int y) {
  const uint8_t* crow;
  if (st.cost_row) {
    crow = st.cost_row;
  } else if (st.cost) {
    crow = st.cost + size_t(y) * st.W * st.D;
  } else {
    // Matching costs of row y from the census images, computed here so they stay in cache.
    const int W = st.W, D = st.D;
    hamming_cost_row(st.census_left + size_t(y) * W, st.census_right + size_t(y) * W, W, st.dmin, D, st.rev.data(),
                     st.costrow.data());
    crow = st.costrow.data();
  }
  return crow;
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
}  // namespace holoscene::stereo::detail
