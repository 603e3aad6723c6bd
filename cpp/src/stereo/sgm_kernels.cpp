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

#include "../core/parallel.hpp"

#define HOLOSCENE_CLONES \
  __attribute__((target_clones("arch=icelake-server", "arch=x86-64-v3", "arch=x86-64-v2", "default")))
#define HOLOSCENE_INLINE inline __attribute__((always_inline))

namespace holoscene::stereo::detail {

// ------------------------------------------------------------------------------------------------
// Census
HOLOSCENE_CLONES
void census_row(const uint8_t* const* rows, int width, int win_w, int win_h, uint64_t* out) {
  // rows[j] points to row (y - win_h/2 + j) of the image padded by win_w/2 columns on both sides.
  const int rw = win_w / 2, rh = win_h / 2;
  const uint8_t* centre = rows[rh] + rw;
  for (int x = 0; x < width; ++x) out[x] = 0;
  for (int j = 0; j < win_h; ++j) {
    for (int i = 0; i < win_w; ++i) {
      if (j == rh && i == rw) continue;
      const uint8_t* nb = rows[j] + i;
      for (int x = 0; x < width; ++x) out[x] = (out[x] << 1) | uint64_t(nb[x] < centre[x]);
    }
  }
}

void census(const uint8_t* img, int width, int height, int win_w, int win_h, uint64_t* out) {
  const int rw = win_w / 2, rh = win_h / 2;
  const int pw = width + 2 * rw;
  // Rows padded horizontally (replicated border); vertical border by clamping the row index.
  std::vector<uint8_t> padded(size_t(height) * pw);
  for (int y = 0; y < height; ++y) {
    uint8_t* p = padded.data() + size_t(y) * pw;
    const uint8_t* s = img + size_t(y) * width;
    std::memset(p, s[0], rw);
    std::memcpy(p + rw, s, width);
    std::memset(p + rw + width, s[width - 1], rw);
  }
  holoscene::detail::parallel_for(0, height, [&](int y) {
    const uint8_t* rows[64];
    for (int j = 0; j < win_h; ++j) {
      const int yy = std::clamp(y - rh + j, 0, height - 1);
      rows[j] = padded.data() + size_t(yy) * pw;
    }
    census_row(rows, width, win_w, win_h, out + size_t(y) * width);
  }, 8);
}

// ------------------------------------------------------------------------------------------------
// Hamming cost
HOLOSCENE_CLONES
void hamming_row(const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost) {
  for (int x = 0; x < width; ++x) {
    const uint64_t c = cl[x];
    const uint64_t* r = rev + (width - 1 - x);
    uint8_t* o = cost + size_t(x) * ndisp;
    for (int k = 0; k < ndisp; ++k) o[k] = uint8_t(__builtin_popcountll(c ^ r[k]));
  }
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
HOLOSCENE_INLINE int16_t path_update(const int16_t* __restrict lp, int16_t mn_prev, const uint8_t* __restrict c,
                                     int nd, int16_t p1, int16_t p2, int16_t* __restrict lo,
                                     int16_t* __restrict acc) {
  const int16_t base = int16_t(mn_prev + p2);
  int16_t mn = SHRT_MAX;
  for (int d = 0; d < nd; ++d) {
    int16_t nb = int16_t(std::min(lp[d - 1], lp[d + 1]) + p1);
    int16_t v = std::min(std::min(lp[d], nb), base);
    v = int16_t(v + int16_t(c[d]) - mn_prev);
    lo[d] = v;
    acc[d] = int16_t(acc[d] + v);
    mn = std::min(mn, v);
  }
  return mn;
}

HOLOSCENE_INLINE int16_t path_start(const uint8_t* __restrict c, int nd, int16_t* __restrict lo,
                                    int16_t* __restrict acc) {
  int16_t mn = SHRT_MAX;
  for (int d = 0; d < nd; ++d) {
    const int16_t v = c[d];
    lo[d] = v;
    acc[d] = int16_t(acc[d] + v);
    mn = std::min(mn, v);
  }
  return mn;
}

}  // namespace

HOLOSCENE_CLONES
void pass_row(PassState& st, int y, int16_t* srow, bool add) {
  const int W = st.W, D = st.D, Ds = st.Ds, s = st.sign;
  const unsigned mask = st.mask;
  const bool first = !st.started;
  st.started = true;
  const int pb = st.cur ^ 1, cb = st.cur;  // previous-row / current-row buffer index
  const uint8_t* irow = st.img + size_t(y) * W;
  const uint8_t* iprev = first ? nullptr : st.img + size_t(y - s) * W;
  const int16_t p1 = st.pen.p1;
  const int16_t* p2t = st.pen.p2_table;
  int16_t* acc = st.acc.data();
  int hb = 0;
  int16_t hmin = 0;
  // predecessor column offsets of the row directions (diag, vert, anti)
  const int qoff[3] = {-s, 0, s};
  for (int i = 0; i < W; ++i) {
    const int x = s > 0 ? i : W - 1 - i;
    const uint8_t* c = st.cost + (size_t(y) * W + x) * D;
    const int ip = irow[x];
    std::memset(acc, 0, sizeof(int16_t) * D);
    if (mask & 1u) {
      int16_t* lo = st.hbuf[hb ^ 1].data() + 1;
      if (i == 0) {
        hmin = path_start(c, D, lo, acc);
      } else {
        const int g = std::abs(ip - int(irow[x - s]));
        hmin = path_update(st.hbuf[hb].data() + 1, hmin, c, D, p1, p2t[g], lo, acc);
      }
      hb ^= 1;
    }
    for (int k = 0; k < 3; ++k) {
      if (!(mask & (2u << k))) continue;
      int16_t* lo = st.rowbuf[k][cb].data() + size_t(x) * Ds + 1;
      const int xq = x + qoff[k];
      if (first || xq < 0 || xq >= W) {
        st.rowmin[k][cb][x] = path_start(c, D, lo, acc);
      } else {
        const int g = std::abs(ip - int(iprev[xq]));
        st.rowmin[k][cb][x] = path_update(st.rowbuf[k][pb].data() + size_t(xq) * Ds + 1, st.rowmin[k][pb][xq], c,
                                          D, p1, p2t[g], lo, acc);
      }
    }
    int16_t* o = srow + size_t(x) * D;
    if (add)
      for (int d = 0; d < D; ++d) o[d] = int16_t(o[d] + acc[d]);
    else
      for (int d = 0; d < D; ++d) o[d] = acc[d];
  }
  st.cur ^= 1;
}

std::vector<int16_t> aggregate(const uint8_t* cost, const uint8_t* img, int width, int height, int ndisp,
                               const Penalties& pen, unsigned dir_mask) {
  std::vector<int16_t> S(size_t(width) * height * ndisp, 0);
  PassState fwd(cost, img, width, height, ndisp, pen, +1, dir_mask & 0xFu);
  PassState bwd(cost, img, width, height, ndisp, pen, -1, (dir_mask >> 4) & 0xFu);
  const size_t rs = size_t(width) * ndisp;
  for (int y = 0; y < height; ++y) pass_row(fwd, y, S.data() + y * rs, false);
  for (int y = height - 1; y >= 0; --y) pass_row(bwd, y, S.data() + y * rs, true);
  return S;
}

// ------------------------------------------------------------------------------------------------
// Winner-take-all
float parabola_offset(int c0, int c1, int c2) {
  const int denom = c0 + c2 - 2 * c1;
  if (denom <= 0) return 0.f;
  return float(c0 - c2) / float(2 * denom);
}

HOLOSCENE_CLONES
void wta_row(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int32_t* work) {
  const int W = width, D = ndisp, dmin = p.dmin;
  int32_t* key_rev = work;      // right-image best (cost << 16 | k), index W - 1 - xr
  int32_t* best = work + W;     // left best k, -1 = invalid
  for (int i = 0; i < W; ++i) key_rev[i] = INT32_MAX;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int x = 0; x < W; ++x) {
    const int16_t* s = S + size_t(x) * D;
    int16_t mn = SHRT_MAX;
    for (int d = 0; d < D; ++d) mn = std::min(mn, s[d]);
    int b = 0;
    while (s[b] != mn) ++b;
    if (p.lr_max_diff >= 0) {
      const int kmin = std::max(0, x - dmin - (W - 1)), kmax = std::min(D - 1, x - dmin);
      int32_t* kr = key_rev + (W - 1 - x + dmin);
      for (int k = kmin; k <= kmax; ++k) kr[k] = std::min(kr[k], (int32_t(s[k]) << 16) | k);
    }
    bool ok = true;
    if (p.uniqueness > 0) {
      int16_t m2 = SHRT_MAX;
      for (int d = 0; d < b - 1; ++d) m2 = std::min(m2, s[d]);
      for (int d = b + 2; d < D; ++d) m2 = std::min(m2, s[d]);
      if (int(m2) * (100 - p.uniqueness) < int(mn) * 100) ok = false;
    }
    best[x] = ok ? b : -1;
    float off = 0.f;
    if (p.subpixel && b > 0 && b < D - 1) off = parabola_offset(s[b - 1], s[b], s[b + 1]);
    disp[x] = ok ? float(dmin + b) + off : nan;
  }
  if (p.lr_max_diff >= 0) {
    for (int x = 0; x < W; ++x) {
      const int b = best[x];
      if (b < 0) continue;
      const int xr = x - dmin - b;
      if (xr < 0 || xr >= W) continue;
      const int kr = key_rev[W - 1 - xr] & 0xFFFF;
      if (std::abs(kr - b) > p.lr_max_diff) disp[x] = nan;
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Post-processing
void filter_speckles(float* disp, int width, int height, int max_size, float max_diff) {
  if (max_size <= 0) return;
  const size_t n = size_t(width) * height;
  std::vector<uint8_t> seen(n, 0);
  std::vector<int32_t> region;
  std::vector<int32_t> stack;
  for (size_t p0 = 0; p0 < n; ++p0) {
    if (seen[p0] || std::isnan(disp[p0])) continue;
    region.clear();
    stack.clear();
    stack.push_back(int32_t(p0));
    seen[p0] = 1;
    while (!stack.empty()) {
      const int32_t p = stack.back();
      stack.pop_back();
      region.push_back(p);
      const int x = p % width, y = p / width;
      const float dp = disp[p];
      const int32_t nbs[4] = {x > 0 ? p - 1 : -1, x + 1 < width ? p + 1 : -1, y > 0 ? p - width : -1,
                              y + 1 < height ? p + width : -1};
      for (int32_t q : nbs) {
        if (q < 0 || seen[q]) continue;
        const float dq = disp[q];
        if (std::isnan(dq) || std::fabs(dq - dp) > max_diff) continue;
        seen[q] = 1;
        stack.push_back(q);
      }
    }
    if (int(region.size()) < max_size)
      for (int32_t p : region) disp[p] = std::numeric_limits<float>::quiet_NaN();
  }
}

void median_valid(float* disp, int width, int height, int ksize, const uint8_t* mask) {
  if (ksize <= 1) return;
  const int r = ksize / 2;
  std::vector<float> out(disp, disp + size_t(width) * height);
  holoscene::detail::parallel_for(0, height, [&](int y) {
    float v[25];
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      if (std::isnan(disp[p]) || (mask && !mask[p])) continue;
      int n = 0;
      for (int yy = std::max(0, y - r); yy <= std::min(height - 1, y + r); ++yy)
        for (int xx = std::max(0, x - r); xx <= std::min(width - 1, x + r); ++xx) {
          const float d = disp[size_t(yy) * width + xx];
          if (!std::isnan(d)) v[n++] = d;
        }
      std::nth_element(v, v + n / 2, v + n);
      out[p] = v[n / 2];
    }
  }, 8);
  std::copy(out.begin(), out.end(), disp);
}

void fill_holes(float* disp, int width, int height, float fallback) {
  const size_t n = size_t(width) * height;
  std::vector<uint8_t> hole(n);
  size_t holes = 0;
  for (size_t p = 0; p < n; ++p) holes += (hole[p] = std::isnan(disp[p]) ? 1 : 0);
  if (holes == 0) return;
  if (holes == n) {
    std::fill(disp, disp + n, fallback);
    return;
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // near[r](p) = nearest valid disparity from p going against direction r (p, p - r, p - 2r, ...).
  std::vector<float> near(8 * n);
  holoscene::detail::parallel_for(0, 8, [&](int r) {
    const int dx = kDirDx[r], dy = kDirDy[r];
    float* nr = near.data() + size_t(r) * n;
    for (int j = 0; j < height; ++j) {
      const int y = dy >= 0 ? j : height - 1 - j;
      for (int i = 0; i < width; ++i) {
        const int x = dx >= 0 ? i : width - 1 - i;
        const size_t p = size_t(y) * width + x;
        if (!hole[p]) {
          nr[p] = disp[p];
          continue;
        }
        const int xq = x - dx, yq = y - dy;
        nr[p] = (xq < 0 || xq >= width || yq < 0 || yq >= height) ? nan : nr[size_t(yq) * width + xq];
      }
    }
  });
  holoscene::detail::parallel_for(0, height, [&](int y) {
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      if (!hole[p]) continue;
      float v[8];
      int m = 0;
      for (int r = 0; r < 8; ++r) {
        const float d = near[size_t(r) * n + p];
        if (!std::isnan(d)) v[m++] = d;
      }
      if (m == 0) continue;  // cannot happen when one pixel is valid? (it can: see second sweep)
      std::sort(v, v + m);
      disp[p] = v[m >= 2 ? 1 : 0];
    }
  }, 8);
  // Pixels that see no valid pixel along any of the 8 directions: repeat from the filled image.
  for (int sweep = 0; sweep < 4; ++sweep) {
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
  median_valid(disp, width, height, 5, hole.data());
}

}  // namespace holoscene::stereo::detail
