#include "holoscene/registration/nearest_grid2d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace holoscene::registration {

namespace {

/// Median distance between consecutive input points, over at most 256 evenly strided pairs (0 if none).
double consecutive_spacing(const double* xy, std::size_t n) {
  if (n < 2) return 0.0;
  const std::size_t pairs = n - 1, take = std::min<std::size_t>(pairs, 256), stride = pairs / take;
  std::vector<double> d;
  d.reserve(take);
  for (std::size_t k = 0; k < take; ++k) {
    const std::size_t i = k * stride;
    const double v = std::hypot(xy[2 * i + 2] - xy[2 * i], xy[2 * i + 3] - xy[2 * i + 1]);
    if (v > 0) d.push_back(v);
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

// Cell index of a scaled coordinate, clamped to [0, n); NaN (inf * 0 on clouds spanning ~1e308) gives the first
// cell, resp. the last for an upper end, so a range widens to the whole grid and the search stays exact.
inline int lower_cell(double f, int n) { return f > 0 ? (f < n - 1 ? static_cast<int>(f) : n - 1) : 0; }
inline int upper_cell(double f, int n) { return f < n - 1 ? (f > 0 ? static_cast<int>(f) : 0) : n - 1; }

}  // namespace

NearestGrid2D::NearestGrid2D(const double* xy, std::size_t n) {
  if (n == 0) return;
  if (n > 0xFFFFFFF0u) throw std::invalid_argument("too many points for NearestGrid2D: " + std::to_string(n));
  double lo[2] = {xy[0], xy[1]}, hi[2] = {xy[0], xy[1]};
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < 2; ++d) {
      const double v = xy[2 * i + d];
      if (!std::isfinite(v)) throw std::invalid_argument("points must be finite (row " + std::to_string(i) + ")");
      lo[d] = std::min(lo[d], v);
      hi[d] = std::max(hi[d], v);
    }
  }
  const double w = hi[0] - lo[0], h = hi[1] - lo[1];
  // At most 4 n + 4096 cells, and never more than 2^26 (256 MB of cell starts; the counts below stay in int range):
  // a larger cloud gets more points per cell, the search stays exact.
  const double max_cells = std::min(4.0 * static_cast<double>(n) + 4096.0, 67108864.0);
  // Smallest cell that keeps the count within budget (cells = (w / c + 1) (h / c + 1) <= max_cells).
  const double a = max_cells - 1.0, b = w + h;
  const double c_budget = (b + std::sqrt(b * b + 4.0 * a * w * h)) / (2.0 * a);
  cell_ = std::max({3.0 * consecutive_spacing(xy, n), c_budget, 1e-9 * std::max({1.0, w, h})});
  inv_cell_ = 1.0 / cell_;
  x0_ = lo[0];
  y0_ = lo[1];
  if (std::isfinite(w) && std::isfinite(h) && std::isfinite(cell_)) {
    nx_ = static_cast<int>(std::min(w * inv_cell_, max_cells)) + 1;
    ny_ = static_cast<int>(std::min(h * inv_cell_, max_cells)) + 1;
  } else {  // a span near DBL_MAX: one cell, the search stays exact
    cell_ = std::numeric_limits<double>::infinity();
    inv_cell_ = 0.0;
    nx_ = ny_ = 1;
  }
  while (static_cast<double>(nx_) * ny_ > 2.0 * max_cells) {  // guard against rounding at the budget edge
    cell_ *= 1.5;
    inv_cell_ = 1.0 / cell_;
    nx_ = static_cast<int>(w * inv_cell_) + 1;
    ny_ = static_cast<int>(h * inv_cell_) + 1;
  }
  auto cell_of = [&](double x, double y) {
    const int ix = lower_cell((x - x0_) * inv_cell_, nx_);
    const int iy = lower_cell((y - y0_) * inv_cell_, ny_);
    return static_cast<std::size_t>(iy) * nx_ + ix;
  };
  const std::size_t cells = static_cast<std::size_t>(nx_) * ny_;
  start_.assign(cells + 1, 0);
  std::vector<std::uint32_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = static_cast<std::uint32_t>(cell_of(xy[2 * i], xy[2 * i + 1]));
    ++start_[cell[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  sorted_.resize(2 * n);
  index_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {  // stable: input order within a cell
    const std::uint32_t k = fill[cell[i]]++;
    sorted_[2 * k] = xy[2 * i];
    sorted_[2 * k + 1] = xy[2 * i + 1];
    index_[k] = static_cast<std::uint32_t>(i);
  }
}

inline bool NearestGrid2D::cell_range(double qx, double qy, double bound_d2, int* ix0, int* ix1, int* iy0, int* iy1) const {
  if (index_.empty() || !(bound_d2 > 0)) return false;
  // Cells overlapped by the bound's square (padded so that rounding never leaves out a qualifying point).
  const double r = std::sqrt(bound_d2) * (1.0 + 1e-9) + 1e-12;
  const double fx0 = (qx - r - x0_) * inv_cell_, fx1 = (qx + r - x0_) * inv_cell_;
  const double fy0 = (qy - r - y0_) * inv_cell_, fy1 = (qy + r - y0_) * inv_cell_;
  if (fx1 < 0 || fy1 < 0 || fx0 >= nx_ || fy0 >= ny_) return false;
  *ix0 = lower_cell(fx0, nx_);
  *ix1 = upper_cell(fx1, nx_);
  *iy0 = lower_cell(fy0, ny_);
  *iy1 = upper_cell(fy1, ny_);
  return true;
}

std::int64_t NearestGrid2D::nearest(double qx, double qy, double bound_d2, double* out_d2) const {
  *out_d2 = std::numeric_limits<double>::infinity();
  int ix0, ix1, iy0, iy1;
  if (!cell_range(qx, qy, bound_d2, &ix0, &ix1, &iy0, &iy1)) return -1;
  double best_d2 = bound_d2;
  std::int64_t best = -1;
  for (int iy = iy0; iy <= iy1; ++iy) {
    const std::size_t row = static_cast<std::size_t>(iy) * nx_;
    // A row's cells [ix0, ix1] are contiguous in sorted_: one scan over all of them.
    const std::uint32_t b = start_[row + ix0], e = start_[row + ix1 + 1];
    const double* p = sorted_.data() + 2 * static_cast<std::size_t>(b);
    for (std::uint32_t k = b; k < e; ++k, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      if (d2 < best_d2) {
        best_d2 = d2;
        best = k;
      }
    }
  }
  if (best < 0) return -1;
  *out_d2 = best_d2;
  return index_[static_cast<std::size_t>(best)];
}

double NearestGrid2D::min_d2_outside(double qx, double qy, double bound_d2, std::uint32_t lo,
                                     std::uint32_t hi) const {
  int ix0, ix1, iy0, iy1;
  if (!cell_range(qx, qy, bound_d2, &ix0, &ix1, &iy0, &iy1)) return bound_d2;
  double best_d2 = bound_d2;
  for (int iy = iy0; iy <= iy1; ++iy) {
    const std::size_t row = static_cast<std::size_t>(iy) * nx_;
    const std::uint32_t b = start_[row + ix0], e = start_[row + ix1 + 1];
    const double* p = sorted_.data() + 2 * static_cast<std::size_t>(b);
    for (std::uint32_t k = b; k < e; ++k, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      const std::uint32_t row_k = index_[k];
      if (d2 < best_d2 && (row_k < lo || row_k > hi)) best_d2 = d2;
    }
  }
  return best_d2;
}

int NearestGrid2D::nearest_k(double qx, double qy, double bound_d2, int k, std::int64_t* out_index,
                             double* out_d2) const {
  int ix0, ix1, iy0, iy1;
  if (k <= 0 || !cell_range(qx, qy, bound_d2, &ix0, &ix1, &iy0, &iy1)) return 0;
  // Usually a few dozen points fall within the bound: gather them without branches, then place each one at its
  // rank (smaller distance first, equal distances in cell order: the order of the insertion below). An insertion
  // sort of unsorted candidates mispredicts at every step; the ranks are O(m^2) compares that vectorise.
  constexpr int kGather = 48;
  const double inf = std::numeric_limits<double>::infinity();
  double cand_d2[kGather];
  std::uint32_t cand[kGather];
  int m = 0;
  bool overflow = false;
  for (int iy = iy0; iy <= iy1 && !overflow; ++iy) {
    const std::size_t row = static_cast<std::size_t>(iy) * nx_;
    const std::uint32_t b = start_[row + ix0], e = start_[row + ix1 + 1];
    const double* p = sorted_.data() + 2 * static_cast<std::size_t>(b);
    for (std::uint32_t i = b; i < e; ++i, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      cand_d2[m] = d2;
      cand[m] = i;
      m += (d2 <= bound_d2) & (d2 < inf);  // the insertion's test below (an overflowed d2 is never a neighbour)
      if (m == kGather) {
        overflow = true;
        break;
      }
    }
  }
  if (!overflow) {
    for (int a = 0; a < m; ++a) {
      const double da = cand_d2[a];
      int rank = 0;
      for (int b = 0; b < m; ++b) rank += (cand_d2[b] < da) | ((cand_d2[b] == da) & (b < a));
      if (rank < k) {
        out_d2[rank] = da;
        out_index[rank] = index_[cand[a]];
      }
    }
    return std::min(m, k);
  }
  int count = 0;
  double worst = std::numeric_limits<double>::infinity();  // the k-th once the list is full
  for (int iy = iy0; iy <= iy1; ++iy) {
    const std::size_t row = static_cast<std::size_t>(iy) * nx_;
    const std::uint32_t b = start_[row + ix0], e = start_[row + ix1 + 1];
    const double* p = sorted_.data() + 2 * static_cast<std::size_t>(b);
    for (std::uint32_t i = b; i < e; ++i, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      if (!(d2 <= bound_d2 && d2 < worst)) continue;
      int j = count < k ? count++ : k - 1;  // insertion into the sorted list
      while (j > 0 && out_d2[j - 1] > d2) {
        out_d2[j] = out_d2[j - 1];
        out_index[j] = out_index[j - 1];
        --j;
      }
      out_d2[j] = d2;
      out_index[j] = index_[i];
      if (count == k) worst = out_d2[k - 1];
    }
  }
  return count;
}

namespace {
inline double dist2(const double* P, std::int64_t j, double qx, double qy) {
  const double dx = P[2 * j] - qx, dy = P[2 * j + 1] - qy;  // the grid's formula: equal values, equal ties
  return dx * dx + dy * dy;
}
}  // namespace

OrderedNearest2D::OrderedNearest2D(const double* xy, std::size_t n, const NearestGrid2D& grid, double max_d2,
                                   std::vector<double>* clearance)
    : xy_(xy), n_(static_cast<std::int64_t>(n)), grid_(grid), max_d2_(max_d2), clearance_(*clearance) {
  if (grid.size() != n) throw std::invalid_argument("OrderedNearest2D: grid and points differ in size");
  if (clearance_.size() != n) clearance_.assign(n, -1.0);
}

double OrderedNearest2D::clearance2(std::int64_t c) {
  double& h = clearance_[static_cast<std::size_t>(c)];
  if (h >= 0) return h;
  // Capped: the test only asks whether 4 d2 < h for d2 < max_d2. Rows c +- 2, when present, bound it from above.
  const double px = xy_[2 * c], py = xy_[2 * c + 1];
  double bound = 4.04 * max_d2_;
  if (c >= 2) bound = std::min(bound, dist2(xy_, c - 2, px, py));
  if (c + 2 < n_) bound = std::min(bound, dist2(xy_, c + 2, px, py));
  const std::uint32_t lo = c > 0 ? static_cast<std::uint32_t>(c - 1) : 0;
  h = grid_.min_d2_outside(px, py, bound, lo, static_cast<std::uint32_t>(c + 1));
  return h;
}

std::int64_t OrderedNearest2D::nearest(double qx, double qy, std::int64_t c, std::int64_t prev, double* out_d2) {
  const double inf = std::numeric_limits<double>::infinity();
  double dc = inf;
  if (c >= n_) c = -1;
  if (c >= 0) {
    dc = dist2(xy_, c, qx, qy);
    double dl = c > 0 ? dist2(xy_, c - 1, qx, qy) : inf, dr = c + 1 < n_ ? dist2(xy_, c + 1, qx, qy) : inf;
    for (int step = 0; step < 8 && (dl < dc || dr < dc); ++step) {
      if (dl < dr) {
        dr = dc, dc = dl, --c;
        dl = c > 0 ? dist2(xy_, c - 1, qx, qy) : inf;
      } else {
        dl = dc, dc = dr, ++c;
        dr = c + 1 < n_ ? dist2(xy_, c + 1, qx, qy) : inf;
      }
    }
    // Every other row k: |q - p_k| >= |p_k - p_c| - |q - p_c| > |q - p_c| (the margin covers rounding).
    if (dc < dl && dc < dr && dc < max_d2_ && 4.0 * dc * (1.0 + 1e-9) < clearance2(c)) {
      *out_d2 = dc;
      return c;
    }
  }
  const double d2p = prev >= 0 ? dist2(xy_, prev, qx, qy) : inf;
  double bound = std::min(max_d2_, d2p);
  if (c != prev && dc < bound) bound = std::nextafter(dc, inf);  // includes c and its ties, nothing farther
  std::int64_t j = grid_.nearest(qx, qy, bound, out_d2);
  if (j < 0 && prev >= 0 && d2p < max_d2_) {
    j = prev;  // nothing strictly closer than the previous match: it is still the nearest
    *out_d2 = d2p;
  }
  return j;
}

void OrderedNearest2D::update(const double* q, std::size_t n, std::int64_t* nn, double* nn_d2) {
  std::int64_t last = -1;  // match of the previous query: the start of a query without a previous match
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t prev = nn[i];
    double d2;
    const std::int64_t j = nearest(q[2 * i], q[2 * i + 1], prev >= 0 ? prev : last, prev, &d2);
    nn[i] = j >= 0 ? j : prev;
    nn_d2[i] = j >= 0 ? d2 : std::numeric_limits<double>::infinity();
    if (j >= 0) last = j;
  }
}

}  // namespace holoscene::registration
