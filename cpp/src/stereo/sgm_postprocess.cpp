// SGM kernels: post-processing of the disparity map (speckle removal, NaN-aware median, hole filling).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "../core/parallel.hpp"
#include "sgm_simd.hpp"

namespace holoscene::stereo::detail {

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

void support_rows(float* disp, const float* weak, int width, int height, int min_support, int y0, int y1) {
  // q counts when it is not weak (then disp[q] is never written here) and within 1 px (false for NaN)
  auto agrees = [&](size_t q, float w) { return weak[q] != weak[q] && std::fabs(disp[q] - w) <= 1.f; };
  for (int y = y0; y < y1; ++y) {
    const bool inner_row = y > 0 && y + 1 < height;
    for (int x = 0; x < width; ++x) {
      const size_t p = size_t(y) * width + x;
      const float w = weak[p];
      if (w != w) continue;
      int n = 0;
      if (inner_row && x > 0 && x + 1 < width) {
        const size_t u = p - width, d = p + width;
        n = agrees(u - 1, w) + agrees(u, w) + agrees(u + 1, w) + agrees(p - 1, w) + agrees(p + 1, w) +
            agrees(d - 1, w) + agrees(d, w) + agrees(d + 1, w);
      } else {
        for (int yy = std::max(0, y - 1); yy <= std::min(height - 1, y + 1); ++yy)
          for (int xx = std::max(0, x - 1); xx <= std::min(width - 1, x + 1); ++xx)
            n += agrees(size_t(yy) * width + xx, w);  // p itself is weak: never counts
      }
      if (n >= min_support) disp[p] = w;
    }
  }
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
