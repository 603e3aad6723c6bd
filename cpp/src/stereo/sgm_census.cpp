// SGM kernels: census transform and Hamming matching cost.
// Inner loops run over the disparity axis (contiguous) so GCC vectorises them (target_clones variants).
#include <algorithm>
#include <cstring>
#include <vector>

#include "../core/parallel.hpp"
#include "sgm_simd.hpp"
#include "sgm_neon.hpp"

namespace holoscene::stereo::detail {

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
#if HOLOSCENE_NEON
  return hamming_row_neon(cl, rev, width, ndisp, cost);
#endif
  hamming_row_generic(cl, rev, width, ndisp, cost);
}

void hamming_cost_row(const uint64_t* cl, const uint64_t* cr, int width, int dmin, int ndisp, uint64_t* rev,
                      uint8_t* cost) {
  // rev[t] = cr(clamp(W - 1 - dmin - t)), so the right pixel of (x, k) is rev[W - 1 - x + k].
  for (int t = 0; t < width + ndisp - 1; ++t) {
    const long j = long(width) - 1 - dmin - t;
    rev[t] = cr[std::clamp<long>(j, 0, width - 1)];
  }
  hamming_row(cl, rev, width, ndisp, cost);
}

void hamming_cost(const uint64_t* cl, const uint64_t* cr, int width, int height, int dmin, int ndisp,
                  uint8_t* cost) {
  holoscene::detail::parallel_for(0, height, [&](int y) {
    std::vector<uint64_t> rev(size_t(width) + ndisp);
    hamming_cost_row(cl + size_t(y) * width, cr + size_t(y) * width, width, dmin, ndisp, rev.data(),
                     cost + size_t(y) * width * ndisp);
  }, 4);
}
}  // namespace holoscene::stereo::detail
