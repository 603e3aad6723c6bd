#pragma once
// Internal: the segment traversal kernels of the occupancy grid (cell units, grids clipped to
// [0, W] x [0, H]): clip_segment, the ordered Amanatides-Woo walk, and the branch-free marking kernel.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace holoscene::grid::detail {

// Per-scan cell marks (OccupancyGrid::Buffer::mark) and the chunking of their dirty flags.
constexpr std::uint8_t kFree = 1, kHit = 2;
constexpr int kChunkShift = 6;
constexpr std::size_t kChunk = std::size_t(1) << kChunkShift;

// Segment a -> b in cell units clipped to [0, W] x [0, H]: its end points, the first and last cells
// (ix, iy) and (ex, ey), the step directions and the number of steps per axis.
struct Clipped {
  double dx, dy;      // b - a (unclipped)
  double p0x, p0y;    // clipped start
  int ix, iy, ex, ey; // start and end cells
  int sx, sy;         // step directions (+1 or -1)
  int nx, ny;         // cell boundaries crossed in x and in y
};

// False when the segment misses the grid. A zero-length segment inside the grid gives its one cell.
inline bool clip_segment(double ax, double ay, double bx, double by, int width, int height, Clipped& c) {
  const double dx = bx - ax, dy = by - ay;
  c.dx = dx;
  c.dy = dy;
  // Liang-Barsky clip to [0, width] x [0, height] (skipped when both ends are inside: most beams).
  double t0 = 0, t1 = 1;
  const bool inside = ax >= 0 && ax < width && ay >= 0 && ay < height && bx >= 0 && bx < width && by >= 0 &&
                      by < height;
  if (dx == 0 && dy == 0) {
    if (!inside) return false;
  } else if (!inside) {
    // one slab [0, size) per axis: a (start) + t d (direction)
    auto clip_axis = [&t0, &t1](double a, double d, int size) {
      if (d == 0) return a >= 0 && a < size;
      double ta = -a / d, tb = (size - a) / d;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      return true;
    };
    if (!clip_axis(ax, dx, width) || !clip_axis(ay, dy, height)) return false;
    if (!(t0 < t1)) return false;
  }
  c.p0x = ax + t0 * dx;
  c.p0y = ay + t0 * dy;
  const double p1x = t1 == 1.0 ? bx : ax + t1 * dx, p1y = t1 == 1.0 ? by : ay + t1 * dy;
  // int(std::floor(p)) and int(std::ceil(p)) without the libm calls (the x86-64 baseline has no
  // roundsd). p is a clipped end point, in [0, n] up to rounding; it is first bounded to [-1, n + 1]
  // (which changes no clamped index) so that the truncation cannot overflow for extreme inputs.
  auto ifloor = [](double p) {
    const int i = int(p);
    return i - int(double(i) > p);
  };
  auto iceil = [](double p) {
    const int i = int(p);
    return i + int(double(i) < p);
  };
  auto bound = [](double p, int n) { return std::min(std::max(p, -1.0), double(n) + 1.0); };
  auto start_index = [&](double p, double dk, int n) {
    p = bound(p, n);
    const int i = dk < 0 ? iceil(p) - 1 : ifloor(p);
    return std::clamp(i, 0, n - 1);
  };
  auto end_index = [&](double p, double dk, int n) {
    p = bound(p, n);
    const int i = dk > 0 ? iceil(p) - 1 : ifloor(p);
    return std::clamp(i, 0, n - 1);
  };
  c.ix = start_index(c.p0x, dx, width);
  c.iy = start_index(c.p0y, dy, height);
  c.ex = end_index(p1x, dx, width);
  c.ey = end_index(p1y, dy, height);
  c.sx = dx > 0 ? 1 : -1;
  c.sy = dy > 0 ? 1 : -1;
  c.nx = dx == 0 ? 0 : std::max(0, (c.ex - c.ix) * c.sx);
  c.ny = dy == 0 ? 0 : std::max(0, (c.ey - c.iy) * c.sy);
  return true;
}

// Exact grid traversal (Amanatides-Woo) of segment a -> b in cell units, clipped to [0, W] x [0, H]:
// calls visit(iy * stride + ix) for every cell the segment crosses with positive length, in order.
// The visitor is taken and returned by value so that its state stays in registers.
template <class Visit>
inline Visit walk_segment(double ax, double ay, double bx, double by, int width, int height, std::int64_t stride,
                          Visit visit) {
  Clipped c;
  if (!clip_segment(ax, ay, bx, by, width, height, c)) return visit;
  const double dx = c.dx, dy = c.dy;
  int nx = c.nx, ny = c.ny;
  constexpr double inf = std::numeric_limits<double>::infinity();
  double tmx = dx == 0 ? inf : (dx > 0 ? (c.ix + 1 - ax) / dx : (c.ix - ax) / dx);
  double tmy = dy == 0 ? inf : (dy > 0 ? (c.iy + 1 - ay) / dy : (c.iy - ay) / dy);
  const double tdx = dx == 0 ? inf : 1.0 / std::abs(dx);
  const double tdy = dy == 0 ? inf : 1.0 / std::abs(dy);
  std::int64_t idx = std::int64_t(c.iy) * stride + c.ix;
  const std::int64_t stepx = c.sx, stepy = std::int64_t(c.sy) * stride;
  visit(idx);
  // Step to the nearer boundary. The x/y pattern of a line is quasi-periodic: a plain branch predicts
  // well here and measured faster than an SSE2 select.
  // While both axes have crossings left, take the nearer one; then the rest of the remaining axis
  // (the same sequence as deciding (ny == 0) | (nx > 0 && tmx < tmy) at every step, fewer instructions).
  if (nx > 0 && ny > 0)
    for (;;) {
      if (tmx < tmy) {
        idx += stepx;
        tmx += tdx;
        visit(idx);
        if (--nx == 0) break;
      } else {
        idx += stepy;
        tmy += tdy;
        visit(idx);
        if (--ny == 0) break;
      }
    }
  for (; nx > 0; --nx) visit(idx += stepx);
  for (; ny > 0; --ny) visit(idx += stepy);
  return visit;
}

// Marks (M[idx] = kFree, and the dirty flag of idx's chunk, D[(idx + off) >> kChunkShift] = 1) the same
// cells as walk_segment, in no particular order and with some cells marked twice (marks are
// idempotent), without a data-dependent branch per cell. Along the major axis u (the one with the
// larger |d|) the line crosses n_u cell boundaries; at each it passes between two cells that are
// neighbours along u, in minor row m = floor(q), where q (the minor distance from the start cell's
// edge) grows by |dv / du| per boundary: both cells are marked. That covers every cell because the
// line moves at most one minor row per major cell (|dv / du| <= 1). q is kept in 24.40 fixed point:
// the error after 1e6 boundaries is < 1e-6 cell, so cells can differ from walk_segment's only where
// the line grazes a corner (crossing length ~1e-6 cell or less). For an x-major line the two cells
// are adjacent bytes of a row: one 16-bit store marks both (and the flags of both chunks, the second
// one sometimes needlessly, which costs apply_marks a skipped chunk, never a wrong update).
inline void mark_segment(double ax, double ay, double bx, double by, int width, int height, std::int64_t stride,
                         std::uint8_t* M, std::uint8_t* D, std::int64_t off) {
  Clipped c;
  if (!clip_segment(ax, ay, bx, by, width, height, c)) return;
  auto mark = [&](std::int64_t idx) {
    M[idx] = kFree;
    D[(idx + off) >> kChunkShift] = 1;
  };
  const std::int64_t start = std::int64_t(c.iy) * stride + c.ix;
  mark(start);
  mark(std::int64_t(c.ey) * stride + c.ex);
  const bool x_major = std::abs(c.dx) >= std::abs(c.dy);
  const int nu = x_major ? c.nx : c.ny, nv = x_major ? c.ny : c.nx;
  if (nu == 0) return;  // one major cell: at most the start and end cells (|dv| <= |du| < 1)
  const double du = x_major ? c.dx : c.dy, dv = x_major ? c.dy : c.dx;
  const double p0u = x_major ? c.p0x : c.p0y, p0v = x_major ? c.p0y : c.p0x;
  const int iu = x_major ? c.ix : c.iy, iv = x_major ? c.iy : c.ix;
  const double slope = std::abs(dv / du);
  // q at the start and at the first major boundary (distance from the start to it along u: (0, 1]).
  const double q0 = std::clamp(dv > 0 ? p0v - iv : (iv + 1) - p0v, 0.0, 1.0);
  const double u1 = std::clamp(du > 0 ? (iu + 1) - p0u : p0u - iu, 0.0, 1.0);
  constexpr int kFrac = 40;
  constexpr double kOne = double(std::int64_t(1) << kFrac);
  std::int64_t q = std::int64_t((q0 + u1 * slope) * kOne + 0.5);
  const std::int64_t dq = std::int64_t(slope * kOne + 0.5);
  const std::int64_t su = x_major ? c.sx : std::int64_t(c.sy) * stride;
  const std::int64_t sv = x_major ? std::int64_t(c.sy) * stride : c.sx;
  std::int64_t base = start;  // the cell before boundary j in minor row 0 of the start
  if (x_major) {
    // The pair (idx, idx + su) as one 16-bit store at the lower address.
    if (su < 0) base -= 1;
    const std::uint16_t both = std::uint16_t(kFree) | std::uint16_t(kFree << 8);
    const std::uint16_t flags = 0x0101;
    for (int j = 0; j < nu; ++j, base += su, q += dq) {
      const std::int64_t m = std::min<std::int64_t>(q >> kFrac, nv);
      const std::int64_t idx = base + m * sv;
      std::memcpy(M + idx, &both, 2);
      std::memcpy(D + ((idx + off) >> kChunkShift), &flags, 2);
    }
  } else {
    for (int j = 0; j < nu; ++j, base += su, q += dq) {
      const std::int64_t m = std::min<std::int64_t>(q >> kFrac, nv);
      const std::int64_t idx = base + m * sv;
      mark(idx);
      mark(idx + su);
    }
  }
}

}  // namespace holoscene::grid::detail
