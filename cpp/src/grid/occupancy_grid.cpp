#include "holoscene/grid/occupancy_grid.hpp"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "holoscene/core/memory.hpp"
#include "../core/format.hpp"
#include "../core/parallel.hpp"
#include "segment_traversal.hpp"
#include "apply_marks_avx2.hpp"
#include "apply_marks_neon.hpp"

#if defined(__SSE2__) && !defined(HOLOSCENE_PORTABLE)
#include <emmintrin.h>
#endif

namespace holoscene::grid {

using detail::kChunk;
using detail::kChunkShift;
using detail::kFree;
using detail::kHit;

namespace {

using holoscene::detail::format_number;

std::atomic<bool> g_allow_avx2{true};  // allow_avx2_for_testing

void require_positive_finite(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0) throw std::invalid_argument(std::string(name) + " must be finite and > 0, got " + format_number(v));
}

}  // namespace

double logit(double p) { return std::log(p / (1.0 - p)); }

void SensorModel::validate() const {
  SensorProbabilities::validate();
  if (!std::isfinite(min_range) || min_range < 0)
    throw std::invalid_argument("min_range must be finite and >= 0, got " + format_number(min_range));
}

void require_rigid(const Eigen::Matrix3d& T, const char* name) {
  if (!T.allFinite()) throw std::invalid_argument(std::string(name) + " must be finite");
  const Eigen::Matrix2d R = T.topLeftCorner<2, 2>();
  const double ortho = (R.transpose() * R - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff();
  if (std::abs(T(2, 0)) > 1e-9 || std::abs(T(2, 1)) > 1e-9 || std::abs(T(2, 2) - 1) > 1e-9)
    throw std::invalid_argument(std::string(name) + " must be a rigid SE(2) matrix with last row [0, 0, 1], got [" +
                                format_number(T(2, 0)) + ", " + format_number(T(2, 1)) + ", " + format_number(T(2, 2)) + "]");
  if (ortho > 1e-6 || R.determinant() < 0)
    throw std::invalid_argument(std::string(name) + " must be rigid: its 2x2 rotation is not orthonormal with det +1 (max |R^T R - I| = " +
                                format_number(ortho) + ", det = " + format_number(R.determinant()) + ")");
}

void require_rigid(const Eigen::Matrix4d& T, const char* name) {
  if (!T.allFinite()) throw std::invalid_argument(std::string(name) + " must be finite");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw std::invalid_argument(std::string(name) + " must be a rigid SE(3) matrix with last row [0, 0, 0, 1]");
  if (ortho > 1e-6 || R.determinant() < 0)
    throw std::invalid_argument(std::string(name) + " must be rigid: its 3x3 rotation is not orthonormal with det +1 (max |R^T R - I| = " +
                                format_number(ortho) + ", det = " + format_number(R.determinant()) + ")");
}

// Cell coordinates stay exact doubles far below 2^53; a translation of 1e307 overflowed (t - origin) / res to
// infinity, and the walk then marked two border cells.
void require_within_reach(const Eigen::Vector2d& t, const Eigen::Vector2d& origin, double resolution,
                          double max_range, const std::string& name) {
  constexpr double kMaxCells = 1e15;
  const Eigen::Vector2d a = (t - origin) / resolution;
  if (!(std::abs(a.x()) <= kMaxCells && std::abs(a.y()) <= kMaxCells))
    throw std::invalid_argument(name + " translation (" + format_number(t.x()) + ", " + format_number(t.y()) +
                                ") is more than 1e15 cells from the grid origin at resolution " +
                                format_number(resolution));
  if (!(max_range / resolution <= kMaxCells))
    throw std::invalid_argument("max_range must be at most 1e15 cells (resolution " + format_number(resolution) +
                                "), got " + format_number(max_range));
}

// ---- exact traversal ------------------------------------------------------------------------------

void traverse_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int width, int height,
                      std::vector<CellIndex>& cells, bool* end_inside) {
  cells.clear();
  if (end_inside) *end_inside = b.x() >= 0 && b.x() < width && b.y() >= 0 && b.y() < height;
  struct Push {
    std::vector<CellIndex>* out;
    int width;
    void operator()(std::int64_t idx) { out->push_back({int(idx % width), int(idx / width)}); }
  };
  detail::walk_segment(a.x(), a.y(), b.x(), b.y(), width, height, width, Push{&cells, width});
}

// ---- grid -----------------------------------------------------------------------------------------

void OccupancyGrid::Buffer::allocate(int w, int h) {
  width = w;
  height = h;
  const std::size_t n = std::size_t(w) * std::size_t(h);
  L.assign(n, 0.f);
  obs.assign(n, 0);
  mark.assign(n, 0);
  // One more flag than chunks: mark_segment sets two adjacent flags with one store.
  dirty.assign(((n + kChunk - 1) >> kChunkShift) + 1, 0);
}

void OccupancyGrid::Buffer::set_mark(std::size_t idx, uint8_t value) {
  mark[idx] = value;
  dirty[idx >> kChunkShift] = 1;
}

OccupancyGrid::OccupancyGrid(double resolution, double width_m, double height_m, const Eigen::Vector2d& origin,
                             const SensorModel& model)
    : resolution_(resolution), origin_(origin), model_(model) {
  require_positive_finite(resolution, "resolution");
  require_positive_finite(width_m, "width_m");
  require_positive_finite(height_m, "height_m");
  if (!origin.allFinite()) throw std::invalid_argument("origin must be finite, got (" + format_number(origin.x()) + ", " + format_number(origin.y()) + ")");
  model_.validate();
  const double wc = std::ceil(width_m / resolution - 1e-9), hc = std::ceil(height_m / resolution - 1e-9);
  if (wc * hc > 2.0e9 || wc > 1e6 || hc > 1e6)
    throw std::invalid_argument("grid too large: " + format_number(wc) + " x " + format_number(hc) + " cells (width_m / resolution, height_m / resolution)");
  // log-odds (4) + observed (1) + mark (1) bytes per cell, checked before allocating (std::bad_alloc otherwise)
  check_memory("OccupancyGrid of " + format_number(wc) + " x " + format_number(hc) +
                   " cells (width_m / resolution x height_m / resolution)",
               std::max(1.0, wc) * std::max(1.0, hc) * 6.0);
  view_.allocate(int(std::max(1.0, wc)), int(std::max(1.0, hc)));
  view_.origin = origin_;
  l_hit_ = float(logit(model_.prob_hit));
  l_miss_ = float(logit(model_.prob_miss));
  l_min_ = float(logit(model_.clamp_min));
  l_max_ = float(logit(model_.clamp_max));
}

void OccupancyGrid::set_parallel_min_cells(std::uint64_t cells) { parallel_min_cells_ = cells; }

void OccupancyGrid::allow_avx2_for_testing(bool allow) { g_allow_avx2.store(allow); }

std::uint64_t OccupancyGrid::apply_marks(Buffer& B, std::vector<std::size_t>* changed) {
  // Each marked cell gets its one update of the scan, in memory order; marks and dirty flags go back
  // to zero. SSE2 (the x86-64 baseline) updates 4 cells per instruction with the same float operations
  // as the scalar path (an add, then a min or max), so both give bit-identical log-odds.
  const std::size_t n = B.mark.size(), nchunk = B.dirty.size();
  float* L = B.L.data();
  uint8_t* O = B.obs.data();
  uint8_t* M = B.mark.data();
  uint8_t* D = B.dirty.data();
  const float lh = l_hit_, lmax = l_max_, lm = l_miss_, lmin = l_min_;
#ifdef HOLOSCENE_GRID_AVX2
  // AVX2 (chosen at run time): 32 flags and 32 marks per test, 8 log-odds per step; ~15 % of insert_scan on
  // the Malaga log.
  if (g_allow_avx2.load(std::memory_order_relaxed) && detail::cpu_has_avx2()) return detail::apply_marks_avx2(L, O, M, D, n, nchunk, {lh, lmax, lm, lmin}, changed);
#endif
  std::uint64_t count = 0;
  auto scalar = [&](std::size_t b, std::size_t e) {
    for (std::size_t j = b; j < e; ++j) {
      if (M[j] == kHit)
        L[j] = std::min(L[j] + lh, lmax);
      else if (M[j] == kFree)
        L[j] = std::max(L[j] + lm, lmin);
      else
        continue;
      O[j] = 1;
      M[j] = 0;
      ++count;
      if (changed) changed->push_back(j);
    }
  };
#if defined(__SSE2__) && !defined(HOLOSCENE_PORTABLE)
  const __m128 vlh = _mm_set1_ps(lh), vlmax = _mm_set1_ps(lmax), vlm = _mm_set1_ps(lm), vlmin = _mm_set1_ps(lmin);
  const __m128i zero = _mm_setzero_si128(), one8 = _mm_set1_epi8(1);
  const __m128i free32 = _mm_set1_epi32(kFree), hit32 = _mm_set1_epi32(kHit);
  __m128i counted = zero;  // per-lane sums of marked cells (_mm_sad_epu8)
#elif HOLOSCENE_NEON
  const detail::MarkUpdateNeon neon(lh, lmax, lm, lmin);
#endif
  for (std::size_t c = 0; c < nchunk; ++c) {
    if (!D[c]) continue;
    D[c] = 0;
    const std::size_t b = c << kChunkShift, e = std::min(n, b + kChunk);
    if (b >= n) continue;  // the spare flag after the last chunk
#if defined(__SSE2__) && !defined(HOLOSCENE_PORTABLE)
    if (e - b < kChunk) {
      scalar(b, e);
      continue;
    }
    for (std::size_t bb = b; bb < e; bb += 16) {
      const __m128i m = _mm_loadu_si128(reinterpret_cast<const __m128i*>(M + bb));
      const __m128i marked = _mm_min_epu8(m, one8);  // 1 where the cell has a mark
      const unsigned unmarked = unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(marked, zero)));
      if (unmarked == 0xFFFF) continue;
      if (changed)
        for (unsigned bits = ~unmarked & 0xFFFFu; bits; bits &= bits - 1) changed->push_back(bb + unsigned(__builtin_ctz(bits)));
      counted = _mm_add_epi64(counted, _mm_sad_epu8(marked, zero));
      __m128i* op = reinterpret_cast<__m128i*>(O + bb);
      _mm_storeu_si128(op, _mm_or_si128(_mm_loadu_si128(op), marked));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(M + bb), zero);
      const __m128i lo = _mm_unpacklo_epi8(m, zero), hi = _mm_unpackhi_epi8(m, zero);
      const __m128i q[4] = {_mm_unpacklo_epi16(lo, zero), _mm_unpackhi_epi16(lo, zero), _mm_unpacklo_epi16(hi, zero),
                            _mm_unpackhi_epi16(hi, zero)};
      for (int k = 0; k < 4; ++k) {
        float* p = L + bb + 4 * k;
        const __m128 l = _mm_loadu_ps(p);
        const __m128 is_hit = _mm_castsi128_ps(_mm_cmpeq_epi32(q[k], hit32));
        const __m128 is_free = _mm_castsi128_ps(_mm_cmpeq_epi32(q[k], free32));
        const __m128 l_hit = _mm_min_ps(_mm_add_ps(l, vlh), vlmax);
        const __m128 l_free = _mm_max_ps(_mm_add_ps(l, vlm), vlmin);
        const __m128 kept = _mm_andnot_ps(_mm_or_ps(is_hit, is_free), l);
        _mm_storeu_ps(p, _mm_or_ps(kept, _mm_or_ps(_mm_and_ps(is_hit, l_hit), _mm_and_ps(is_free, l_free))));
      }
    }
#elif HOLOSCENE_NEON
    if (e - b < kChunk) {
      scalar(b, e);
      continue;
    }
    for (std::size_t bb = b; bb < e; bb += 16) count += neon.step16(L, O, M, bb, changed);
#else
    scalar(b, e);
#endif
  }
#if defined(__SSE2__) && !defined(HOLOSCENE_PORTABLE)
  std::uint64_t lanes[2];
  std::memcpy(lanes, &counted, sizeof lanes);
  count += lanes[0] + lanes[1];
#endif
  return count;
}

void OccupancyGrid::clear_marks(Buffer& B) {
  for (std::size_t c = 0; c < B.dirty.size(); ++c) {
    if (!B.dirty[c]) continue;
    B.dirty[c] = 0;
    const std::size_t b = std::min(B.mark.size(), c << kChunkShift), e = std::min(B.mark.size(), b + kChunk);
    std::fill(B.mark.begin() + std::ptrdiff_t(b), B.mark.begin() + std::ptrdiff_t(e), uint8_t(0));
  }
}

void OccupancyGrid::insert_scan(const double* ranges, const double* angles, std::size_t n,
                                const Eigen::Matrix3d& T_world_sensor, double max_range) {
  require_rigid(T_world_sensor, "T_world_sensor");
  require_within_reach(T_world_sensor.block<2, 1>(0, 2), origin_, resolution_, max_range, "T_world_sensor");
  insert_affine(ranges, angles, n, T_world_sensor.topLeftCorner<2, 2>(), T_world_sensor.block<2, 1>(0, 2), max_range);
}

void OccupancyGrid::insert_scan(const double* ranges, const double* angles, std::size_t n,
                                const Eigen::Matrix4d& T_world_sensor, double max_range) {
  require_rigid(T_world_sensor, "T_world_sensor");
  require_within_reach(T_world_sensor.block<2, 1>(0, 3), origin_, resolution_, max_range, "T_world_sensor");
  insert_affine(ranges, angles, n, T_world_sensor.topLeftCorner<2, 2>(), T_world_sensor.block<2, 1>(0, 3), max_range);
}

void OccupancyGrid::validate_beams(const double* ranges, const double* angles, std::size_t n, double max_range,
                                   const std::string& where) {
  require_positive_finite(max_range, "max_range");
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(ranges[i]) || ranges[i] < 0)
      throw std::invalid_argument("ranges must be >= 0 and not NaN (+inf means no return), got ranges[" + where +
                                  std::to_string(i) + "] = " + format_number(ranges[i]));
    if (!std::isfinite(angles[i]))
      throw std::invalid_argument("angles must be finite, got angles[" + where + std::to_string(i) + "] = " + format_number(angles[i]));
  }
}

void OccupancyGrid::insert_scans(const double* ranges, const double* angles, std::size_t n_scans, std::size_t n_beams,
                                 bool angles_per_scan, const Eigen::Matrix3d* T_world_sensor, double max_range) {
  // Validate everything first: a bad scan in the batch leaves the grid untouched.
  for (std::size_t s = 0; s < n_scans; ++s) {
    require_rigid(T_world_sensor[s], ("T_world_sensor[" + std::to_string(s) + "]").c_str());
    require_within_reach(T_world_sensor[s].block<2, 1>(0, 2), origin_, resolution_, max_range,
                         "T_world_sensor[" + std::to_string(s) + "]");
    validate_beams(ranges + s * n_beams, angles + (angles_per_scan ? s * n_beams : 0), n_beams, max_range,
                   std::to_string(s) + ", ");
  }
  for (std::size_t s = 0; s < n_scans; ++s)
    insert_affine(ranges + s * n_beams, angles + (angles_per_scan ? s * n_beams : 0), n_beams,
                  T_world_sensor[s].topLeftCorner<2, 2>(), T_world_sensor[s].block<2, 1>(0, 2), max_range);
}

void OccupancyGrid::insert_affine(const double* ranges, const double* angles, std::size_t n, const Eigen::Matrix2d& A_in,
                                  const Eigen::Vector2d& t_in, double max_range) {
  validate_beams(ranges, angles, n, max_range, "");
  // Pose in the frame of the buffer that is updated.
  Eigen::Matrix2d A = A_in;
  Eigen::Vector2d t = t_in;
  if (rolling_) {
    const Eigen::Matrix2d R = T_anchor_grid_.topLeftCorner<2, 2>();
    A = R * A_in;
    t = R * t_in + T_anchor_grid_.block<2, 1>(0, 2);
  }
  Buffer& B = target();
  const double inv = 1.0 / resolution_;
  const Eigen::Vector2d a = (t - B.origin) * inv;
  // Beam end points in cell units (no-return beams: at max_range), computed once.
  // A laser's beam angles rarely change between scans: their cosines and sines are cached.
  if (cached_angles_.size() != n || !std::equal(angles, angles + n, cached_angles_.begin())) {
    cached_angles_.assign(angles, angles + n);
    cached_cos_sin_.resize(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
      cached_cos_sin_[2 * i] = std::cos(angles[i]);
      cached_cos_sin_[2 * i + 1] = std::sin(angles[i]);
    }
  }
  ends_.resize(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = std::min(ranges[i], max_range) * inv;
    const double c = cached_cos_sin_[2 * i] * r, sn = cached_cos_sin_[2 * i + 1] * r;
    ends_[2 * i] = a.x() + A(0, 0) * c + A(0, 1) * sn;
    ends_[2 * i + 1] = a.y() + A(1, 0) * c + A(1, 1) * sn;
  }
  // Mark first, update after: the walk only stores a mark per cell it crosses (no load, no branch on
  // what earlier beams did), and apply_marks() then gives every marked cell its one update. Beams
  // 0.5 deg apart share most cells near the sensor (~2.6 visits per updated cell on the Malaga log),
  // so a walk that had to test each cell before updating it paid a mispredicted branch for much of
  // that sharing.
  // Free space first; the returns are marked after it so that a hit overrides a miss of the same scan.
  // With several threads the grid is cut into bands at the sensor (rows or columns, whichever splits
  // the beams' length more evenly); each thread walks every beam clipped to its own band, so no cell
  // is shared, and the second band keeps its own dirty flags (a 64-cell chunk can straddle the cut).
  uint8_t* M = B.mark.data();
  auto walk_band = [&](int c0, int c1, int r0, int r1, uint8_t* D) {
    if (c1 <= c0 || r1 <= r0) return;
    const std::int64_t off = std::int64_t(r0) * B.width + c0;
    const double ax = a.x() - c0, ay = a.y() - r0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = ranges[i];
      if (r < model_.min_range) continue;
      if (r >= max_range && !model_.clear_no_return) continue;
      detail::mark_segment(ax, ay, ends_[2 * i] - c0, ends_[2 * i + 1] - r0, c1 - c0, r1 - r0, B.width, M + off, D, off);
    }
  };
  const int threads = holoscene::get_num_threads();
  // Beam length (~ cells visited) on each side of the sensor, per axis.
  double lx[2] = {0, 0}, ly[2] = {0, 0};
  if (threads > 1)
    for (std::size_t i = 0; i < n; ++i) {
      const double ddx = ends_[2 * i] - a.x(), ddy = ends_[2 * i + 1] - a.y();
      const double len = std::abs(ddx) + std::abs(ddy);
      lx[ddx >= 0] += len;
      ly[ddy >= 0] += len;
    }
  // Threads only pay off for big scans (a 361-beam laser scan is ~0.1 ms of work: a parallel region
  // costs more than it saves on a busy machine).
  if (threads <= 1 || lx[0] + lx[1] < double(parallel_min_cells_)) {
    walk_band(0, B.width, 0, B.height, B.dirty.data());
  } else {
    const bool split_rows = std::abs(ly[0] - ly[1]) <= std::abs(lx[0] - lx[1]);
    const int cut = split_rows ? std::clamp(int(std::floor(a.y())), 0, B.height) : std::clamp(int(std::floor(a.x())), 0, B.width);
    band_dirty_.assign(B.dirty.size(), 0);
    holoscene::detail::parallel_for(0, 2, [&](int k) {
      uint8_t* D = k == 0 ? B.dirty.data() : band_dirty_.data();
      if (split_rows)
        k == 0 ? walk_band(0, B.width, 0, cut, D) : walk_band(0, B.width, cut, B.height, D);
      else
        k == 0 ? walk_band(0, cut, 0, B.height, D) : walk_band(cut, B.width, 0, B.height, D);
    });
    for (std::size_t c = 0; c < band_dirty_.size(); ++c) B.dirty[c] |= band_dirty_[c];
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double r = ranges[i];
    if (r < model_.min_range || r >= max_range) continue;
    const double ex = ends_[2 * i], ey = ends_[2 * i + 1];
    if (!(ex >= 0 && ex < B.width && ey >= 0 && ey < B.height)) continue;
    B.set_mark(std::size_t(ey) * std::size_t(B.width) + std::size_t(ex), kHit);
  }
  apply_scan_marks(B);
}

void OccupancyGrid::apply_scan_marks(Buffer& B) {
  update_count_ += apply_marks(B, rolling_ ? &changed_ : nullptr);
  if (rolling_) {
    refresh_view_cells(changed_);
    changed_.clear();
  }
}

void OccupancyGrid::insert_points(const double* xy, std::size_t n) {
  for (std::size_t i = 0; i < 2 * n; ++i)
    if (!std::isfinite(xy[i])) throw std::invalid_argument("points must be finite, got a non-finite value in row " + std::to_string(i / 2));
  Buffer& B = target();
  const Eigen::Matrix2d R = T_anchor_grid_.topLeftCorner<2, 2>();
  const Eigen::Vector2d tt = T_anchor_grid_.block<2, 1>(0, 2);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector2d p(xy[2 * i], xy[2 * i + 1]);
    if (rolling_) p = R * p + tt;
    const Eigen::Vector2d c = (p - B.origin) / resolution_;
    if (!(c.x() >= 0 && c.x() < B.width && c.y() >= 0 && c.y() < B.height)) continue;
    B.set_mark(std::size_t(c.y()) * std::size_t(B.width) + std::size_t(c.x()), kHit);  // c >= 0: truncation = floor
  }
  apply_scan_marks(B);
}

void OccupancyGrid::add_log_odds(const float* delta) {
  const int W = view_.width, H = view_.height;
  std::uint64_t count = 0;
  if (!rolling_) {
    for (std::size_t i = 0, n = std::size_t(W) * H; i < n; ++i) {
      const float d = delta[i];
      if (!std::isfinite(d) || d == 0.f) continue;
      view_.L[i] = std::clamp(view_.L[i] + d, l_min_, l_max_);
      view_.obs[i] = 1;
      ++count;
    }
  } else {
    const Eigen::Matrix2d R = T_anchor_grid_.topLeftCorner<2, 2>();
    const Eigen::Vector2d tt = T_anchor_grid_.block<2, 1>(0, 2);
    Buffer& B = anchor_;
    for (int iy = 0; iy < H; ++iy)
      for (int ix = 0; ix < W; ++ix) {
        const float d = delta[std::size_t(iy) * W + ix];
        if (!std::isfinite(d) || d == 0.f) continue;
        const Eigen::Vector2d p = R * (origin_ + resolution_ * Eigen::Vector2d(ix + 0.5, iy + 0.5)) + tt;
        const Eigen::Vector2d c = (p - B.origin) / resolution_;
        if (!(c.x() >= 0 && c.x() < B.width && c.y() >= 0 && c.y() < B.height)) continue;
        const std::int64_t idx = std::int64_t(std::floor(c.y())) * B.width + std::int64_t(std::floor(c.x()));
        if (B.mark[idx]) continue;  // several grid cells can fall into one anchor cell: the first one wins
        B.set_mark(std::size_t(idx), 1);
        B.L[idx] = std::clamp(B.L[idx] + d, l_min_, l_max_);
        B.obs[idx] = 1;
        ++count;
      }
    clear_marks(B);
    refresh_view();
  }
  update_count_ += count;
}

void OccupancyGrid::assign(const float* log_odds, const uint8_t* observed) {
  const std::size_t n = view_.L.size();
  for (std::size_t i = 0; i < n; ++i)
    if (std::isnan(log_odds[i])) throw std::invalid_argument("log_odds must not contain NaN (index " + std::to_string(i) + ")");
  std::copy(log_odds, log_odds + n, view_.L.begin());
  for (std::size_t i = 0; i < n; ++i) view_.obs[i] = observed[i] ? 1 : 0;
  rolling_ = false;
  T_anchor_grid_.setIdentity();
  anchor_ = Buffer();
}

void OccupancyGrid::clear() {
  std::fill(view_.L.begin(), view_.L.end(), 0.f);
  std::fill(view_.obs.begin(), view_.obs.end(), 0);
  std::fill(anchor_.L.begin(), anchor_.L.end(), 0.f);
  std::fill(anchor_.obs.begin(), anchor_.obs.end(), 0);
}

void OccupancyGrid::move(const Eigen::Matrix3d& T_new_old) {
  require_rigid(T_new_old, "T_new_old");
  if (!rolling_) {
    // The anchor frame is the grid frame at the first move; the buffer holds the grid at any rotation.
    const int W = view_.width, H = view_.height;
    const int diag = int(std::ceil(std::hypot(double(W), double(H))));
    const int margin = std::max(8, diag / 4);
    const int S = diag + 2 * margin;
    check_memory("rolling OccupancyGrid anchor buffer of " + format_number(S) + " x " + format_number(S) + " cells",
                 double(S) * S * 6.0);
    anchor_.allocate(S, S);
    const int offx = (W - S) / 2, offy = (H - S) / 2;  // anchor cell (0, 0) = grid cell (offx, offy)
    anchor_.origin = origin_ + resolution_ * Eigen::Vector2d(offx, offy);
    for (int iy = 0; iy < H; ++iy)
      for (int ix = 0; ix < W; ++ix) {
        const std::size_t src = std::size_t(iy) * W + ix;
        const std::size_t dst = std::size_t(iy - offy) * S + (ix - offx);
        anchor_.L[dst] = view_.L[src];
        anchor_.obs[dst] = view_.obs[src];
      }
    rolling_ = true;
    T_anchor_grid_.setIdentity();
  }
  // Rigid inverse of T_new_old.
  Eigen::Matrix3d T_old_new = Eigen::Matrix3d::Identity();
  const Eigen::Matrix2d R = T_new_old.topLeftCorner<2, 2>();
  T_old_new.topLeftCorner<2, 2>() = R.transpose();
  T_old_new.block<2, 1>(0, 2) = -R.transpose() * T_new_old.block<2, 1>(0, 2);
  T_anchor_grid_ = T_anchor_grid_ * T_old_new;
  // Re-orthonormalise the accumulated rotation (keeps thousands of composed moves rigid).
  const double th = std::atan2(T_anchor_grid_(1, 0), T_anchor_grid_(0, 0));
  T_anchor_grid_(0, 0) = std::cos(th);
  T_anchor_grid_(0, 1) = -std::sin(th);
  T_anchor_grid_(1, 0) = std::sin(th);
  T_anchor_grid_(1, 1) = std::cos(th);
  recentre_anchor();
  refresh_view();
}

void OccupancyGrid::recentre_anchor() {
  const int W = view_.width, H = view_.height, S = anchor_.width;
  const Eigen::Matrix2d R = T_anchor_grid_.topLeftCorner<2, 2>();
  const Eigen::Vector2d tt = T_anchor_grid_.block<2, 1>(0, 2);
  bool inside = true;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d corner = origin_ + resolution_ * Eigen::Vector2d((k & 1) ? W : 0, (k & 2) ? H : 0);
    const Eigen::Vector2d c = (R * corner + tt - anchor_.origin) / resolution_;
    if (c.x() < 1 || c.y() < 1 || c.x() > S - 1 || c.y() > S - 1) inside = false;
  }
  if (inside) return;
  const Eigen::Vector2d centre = origin_ + 0.5 * resolution_ * Eigen::Vector2d(W, H);
  const Eigen::Vector2d cc = (R * centre + tt - anchor_.origin) / resolution_;
  const int kx = int(std::lround(cc.x() - 0.5 * S)), ky = int(std::lround(cc.y() - 0.5 * S));
  Buffer nb;
  nb.allocate(S, S);
  nb.origin = anchor_.origin + resolution_ * Eigen::Vector2d(kx, ky);
  for (int iy = 0; iy < S; ++iy) {
    const int sy = iy + ky;
    if (sy < 0 || sy >= S) continue;
    for (int ix = 0; ix < S; ++ix) {
      const int sx = ix + kx;
      if (sx < 0 || sx >= S) continue;
      nb.L[std::size_t(iy) * S + ix] = anchor_.L[std::size_t(sy) * S + sx];
      nb.obs[std::size_t(iy) * S + ix] = anchor_.obs[std::size_t(sy) * S + sx];
    }
  }
  anchor_ = std::move(nb);
}

OccupancyGrid::ViewMap OccupancyGrid::view_map() const {
  const Eigen::Matrix2d R = T_anchor_grid_.topLeftCorner<2, 2>();
  const Eigen::Vector2d tt = T_anchor_grid_.block<2, 1>(0, 2);
  ViewMap m;
  m.c00 = (R * (origin_ + 0.5 * resolution_ * Eigen::Vector2d(1, 1)) + tt - anchor_.origin) * (1.0 / resolution_);
  m.step_x = R.col(0);
  m.step_y = R.col(1);
  return m;
}

// The anchor cell that grid cell (ix, iy) shows (nearest neighbour of its centre), or -1 outside the
// anchor. refresh_view and refresh_view_cells both go through here, so they always agree.
inline std::int64_t OccupancyGrid::anchor_index(const ViewMap& m, int ix, int iy) const {
  const Eigen::Vector2d c = m.c00 + double(ix) * m.step_x + double(iy) * m.step_y;
  const int S = anchor_.width;
  // floor() without the libm call of the x86-64 baseline; |c| is bounded by the anchor size here
  // (the anchor is recentred to keep the view inside it), the range test keeps the casts defined.
  if (!(c.x() >= 0 && c.x() < S && c.y() >= 0 && c.y() < S)) return -1;
  return std::int64_t(int(c.y())) * S + int(c.x());
}

void OccupancyGrid::refresh_view() {
  const int W = view_.width, H = view_.height;
  const ViewMap m = view_map();
  holoscene::detail::parallel_for(0, H, [&](int iy) {
    float* Lrow = view_.L.data() + std::size_t(iy) * W;
    uint8_t* Orow = view_.obs.data() + std::size_t(iy) * W;
    for (int ix = 0; ix < W; ++ix) {
      const std::int64_t idx = anchor_index(m, ix, iy);
      Lrow[ix] = idx >= 0 ? anchor_.L[std::size_t(idx)] : 0.f;
      Orow[ix] = idx >= 0 ? anchor_.obs[std::size_t(idx)] : 0;
    }
  }, 16);
}

void OccupancyGrid::refresh_view_cells(const std::vector<std::size_t>& changed) {
  // Only the grid cells that show a changed anchor cell are copied. The grid cells whose centre falls
  // into anchor cell (ax, ay) lie in the rotated image of that unit square, in grid coordinates
  // v = R^T (c - c00) = v(ax, ay) + (the square's corner offsets); anchor_index decides exactly.
  const int W = view_.width, H = view_.height, S = anchor_.width;
  if (changed.size() * 8 > std::size_t(W) * H) {  // a large part of the grid changed: resample all of it
    refresh_view();
    return;
  }
  const ViewMap m = view_map();
  const Eigen::Vector2d ex(m.step_x.x(), m.step_y.x()), ey(m.step_x.y(), m.step_y.y());  // R^T e1, R^T e2
  const Eigen::Vector2d v00 = -(m.c00.x() * ex + m.c00.y() * ey);
  Eigen::Vector2d lo(0, 0), hi(0, 0);  // bounding box of the square's image relative to its corner (ax, ay)
  for (const Eigen::Vector2d& corner : {ex, ey, Eigen::Vector2d(ex + ey)}) {
    lo = lo.cwiseMin(corner);
    hi = hi.cwiseMax(corner);
  }
  lo.array() -= 1e-6;  // a margin against rounding
  hi.array() += 1e-6;
  // Grid cell centres sit at integer v: candidates are ceil(v + lo) .. floor(v + hi), clipped to the grid
  // (v is bounded first so that the casts are defined).
  auto first = [](double v, int n) {
    v = std::min(std::max(v, -1.0), double(n));
    const int i = int(v) + (double(int(v)) < v);  // ceil
    return std::max(0, i);
  };
  auto last = [](double v, int n) {
    v = std::min(std::max(v, -1.0), double(n));
    const int i = int(v) - (double(int(v)) > v);  // floor
    return std::min(n - 1, i);
  };
  std::size_t row = 0, row_start = 0;  // changed is in memory order: rows advance monotonically
  for (const std::size_t idx : changed) {
    while (idx >= row_start + std::size_t(S)) {
      ++row;
      row_start += std::size_t(S);
    }
    const Eigen::Vector2d v = v00 + double(idx - row_start) * ex + double(row) * ey;
    const int x0 = first(v.x() + lo.x(), W), x1 = last(v.x() + hi.x(), W);
    const int y0 = first(v.y() + lo.y(), H), y1 = last(v.y() + hi.y(), H);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix)
        if (anchor_index(m, ix, iy) == std::int64_t(idx)) {
          view_.L[std::size_t(iy) * W + ix] = anchor_.L[idx];
          view_.obs[std::size_t(iy) * W + ix] = anchor_.obs[idx];
        }
  }
}

}  // namespace holoscene::grid
