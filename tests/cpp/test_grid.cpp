#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <set>

#include "holoscene/grid/grow_region.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/grid/octomap3d.hpp"

using holoscene::grid::CellIndex;
using holoscene::grid::OccupancyGrid;
using holoscene::grid::OctoMap3D;
using holoscene::grid::SensorModel;

namespace {

// Length of the part of segment a->b inside the box [x0, x0+1] x [y0, y0+1] (Liang-Barsky).
double length_in_box(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double x0, double y0) {
  const Eigen::Vector2d d = b - a;
  double t0 = 0, t1 = 1;
  const double lo[2] = {x0, y0}, hi[2] = {x0 + 1, y0 + 1};
  for (int k = 0; k < 2; ++k) {
    if (d[k] == 0) {
      if (a[k] < lo[k] || a[k] > hi[k]) return 0;
      continue;
    }
    double ta = (lo[k] - a[k]) / d[k], tb = (hi[k] - a[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t1 > t0 ? (t1 - t0) * d.norm() : 0;
}

}  // namespace

TEST(GridTraversal, MatchesBruteForceOnRandomBeams) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-5, 45), uy(-5, 35);
  const int W = 40, H = 30;
  std::vector<CellIndex> cells;
  int crossing = 0;  // trials whose segment crosses the grid (the test must exercise real traversals)
  for (int trial = 0; trial < 3000; ++trial) {
    const Eigen::Vector2d a(ux(rng), uy(rng)), b(ux(rng), uy(rng));
    holoscene::grid::traverse_segment(a, b, W, H, cells);
    std::set<std::pair<int, int>> got;
    for (const auto& c : cells) {
      ASSERT_TRUE(c.ix >= 0 && c.ix < W && c.iy >= 0 && c.iy < H);
      EXPECT_TRUE(got.insert({c.ix, c.iy}).second) << "cell listed twice in trial " << trial;
    }
    // Consecutive cells are 4-neighbours (no gaps).
    for (std::size_t i = 1; i < cells.size(); ++i)
      EXPECT_EQ(std::abs(cells[i].ix - cells[i - 1].ix) + std::abs(cells[i].iy - cells[i - 1].iy), 1);
    for (int iy = 0; iy < H; ++iy)
      for (int ix = 0; ix < W; ++ix) {
        const double len = length_in_box(a, b, ix, iy);
        const bool listed = got.count({ix, iy}) > 0;
        if (len > 1e-7) EXPECT_TRUE(listed) << "missed cell " << ix << "," << iy << " trial " << trial;
        if (listed && len <= 1e-9) ADD_FAILURE() << "spurious cell (no crossing) " << ix << "," << iy << " trial " << trial;
      }
    if (!cells.empty()) ++crossing;
  }
  EXPECT_GT(crossing, 1500);
}

TEST(GridTraversal, InsertScanMarksExactlyTheCrossedCells) {
  // insert_scan marks cells with its own (branch-free) kernel, not traverse_segment: check it against
  // the brute force too. Free cells = crossed with positive length by some beam; hit cells override.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  const int W = 37, H = 29;  // 1073 cells: not a multiple of the 64-cell mark chunks
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    SensorModel m;
    m.clear_no_return = trial % 2 == 1;
    OccupancyGrid g(1.0, W, H, Eigen::Vector2d(0, 0), m);
    const Eigen::Vector2d o(-6 + 49 * U(rng), -6 + 41 * U(rng));  // inside and outside the grid
    const double th = 2 * M_PI * U(rng), max_range = 30;
    Eigen::Matrix3d T;
    T << std::cos(th), -std::sin(th), o.x(), std::sin(th), std::cos(th), o.y(), 0, 0, 1;
    const int n = 1 + int(60 * U(rng));
    std::vector<double> r(n), a(n);
    for (int i = 0; i < n; ++i) {
      a[i] = -M_PI + 2 * M_PI * U(rng);
      r[i] = U(rng) < 0.1 ? INFINITY : 25 * U(rng);
    }
    g.insert_scan(r.data(), a.data(), n, T, max_range);
    std::vector<double> longest(W * H, 0.0);
    std::vector<char> hit(W * H, 0);
    for (int i = 0; i < n; ++i) {
      if (r[i] >= max_range && !m.clear_no_return) continue;
      const Eigen::Vector2d b = o + std::min(r[i], max_range) * Eigen::Vector2d(std::cos(th + a[i]), std::sin(th + a[i]));
      if (r[i] < max_range && b.x() >= 0 && b.x() < W && b.y() >= 0 && b.y() < H) hit[int(b.y()) * W + int(b.x())] = 1;
      for (int iy = 0; iy < H; ++iy)
        for (int ix = 0; ix < W; ++ix)
          longest[iy * W + ix] = std::max(longest[iy * W + ix], length_in_box(o, b, ix, iy));
    }
    const float lh = float(std::log(0.7 / 0.3)), lm = float(std::log(0.4 / 0.6));
    std::uint64_t expected_updates = 0;
    for (int k = 0; k < W * H; ++k) {
      const bool observed = g.observed_data()[k] != 0;
      if (hit[k]) {
        EXPECT_EQ(g.log_odds_data()[k], lh) << "hit cell " << k << " trial " << trial;
      } else if (longest[k] > 1e-7) {
        EXPECT_EQ(g.log_odds_data()[k], lm) << "missed free cell " << k << " trial " << trial;
      } else if (longest[k] <= 1e-9) {
        EXPECT_FALSE(observed) << "spurious cell " << k << " trial " << trial;
      }
      expected_updates += observed;
      checked += observed;
    }
    EXPECT_EQ(g.update_count(), expected_updates) << "trial " << trial;
  }
  EXPECT_GT(checked, 5000);
}

TEST(GridTraversal, AxisAlignedAndDegenerate) {
  std::vector<CellIndex> cells;
  holoscene::grid::traverse_segment({0.5, 0.5}, {4.5, 0.5}, 10, 10, cells);
  ASSERT_EQ(cells.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(cells[i].ix, i);
  holoscene::grid::traverse_segment({3.5, 7.5}, {3.5, 2.2}, 10, 10, cells);
  ASSERT_EQ(cells.size(), 6u);
  EXPECT_EQ(cells.front().iy, 7);
  EXPECT_EQ(cells.back().iy, 2);
  holoscene::grid::traverse_segment({-3, -3}, {-1, -2}, 10, 10, cells);  // outside
  EXPECT_TRUE(cells.empty());
  holoscene::grid::traverse_segment({2.5, 2.5}, {2.5, 2.5}, 10, 10, cells);  // zero length
  ASSERT_EQ(cells.size(), 1u);
}

TEST(Grid, DefaultSensorModelIsOctoMaps) {
  const SensorModel m;
  const holoscene::grid::OctoMapConfig c;
  EXPECT_NEAR(std::log(m.clamp_max / (1 - m.clamp_max)), 3.5, 0.02);
  EXPECT_NEAR(std::log(m.clamp_min / (1 - m.clamp_min)), -2.0, 0.02);
  EXPECT_EQ(m.clamp_min, c.clamp_min);
  EXPECT_EQ(m.clamp_max, c.clamp_max);
  EXPECT_EQ(m.prob_hit, c.prob_hit);
  EXPECT_EQ(m.prob_miss, c.prob_miss);
  holoscene::grid::OctoMapConfig bad;
  bad.clamp_min = 0.6;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(Grid, LogOddsArithmeticAndClamping) {
  SensorModel m;
  OccupancyGrid g(1.0, 10, 1, Eigen::Vector2d(0, 0), m);
  const double r = 5.5, a = 0;
  const float lh = float(std::log(0.7 / 0.3)), lm = float(std::log(0.4 / 0.6));
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 0.5;
  T(1, 2) = 0.5;
  g.insert_scan(&r, &a, 1, T, 100.0);
  const float* L = g.log_odds_data();
  for (int i = 0; i < 6; ++i) EXPECT_FLOAT_EQ(L[i], lm) << i;
  EXPECT_FLOAT_EQ(L[6], lh);
  for (int i = 7; i < 10; ++i) EXPECT_EQ(L[i], 0.f);
  for (int k = 0; k < 20; ++k) g.insert_scan(&r, &a, 1, T, 100.0);
  EXPECT_FLOAT_EQ(L[6], float(std::log(m.clamp_max / (1 - m.clamp_max))));
  EXPECT_FLOAT_EQ(L[0], float(std::log(m.clamp_min / (1 - m.clamp_min))));
  EXPECT_EQ(g.update_count(), 21u * 7u);
}

TEST(Grid, OneUpdatePerCellPerScanAndHitsWin) {
  OccupancyGrid g(1.0, 20, 20, Eigen::Vector2d(0, 0));
  // Two beams along the same line: one returns at cell 5, one passes through it to cell 9.
  const double ranges[3] = {5.2, 9.2, 9.2}, angles[3] = {0, 0, 0};  // returns in cells 5 and 9
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 0.5;
  T(1, 2) = 10.5;
  g.insert_scan(ranges, angles, 3, T, 100.0);
  const float* row = g.log_odds_data() + 10 * 20;
  const float lh = float(std::log(0.7 / 0.3)), lm = float(std::log(0.4 / 0.6));
  EXPECT_FLOAT_EQ(row[5], lh);  // hit wins over the other beams' misses
  EXPECT_FLOAT_EQ(row[9], lh);
  for (int i : {0, 1, 2, 3, 4, 6, 7, 8}) EXPECT_FLOAT_EQ(row[i], lm) << i;  // one miss only
  for (int i = 10; i < 20; ++i) EXPECT_EQ(row[i], 0.f) << i;                // unknown behind
  EXPECT_EQ(g.update_count(), 10u);
}

TEST(Grid, EveryScanGetsAllItsUpdates) {
  // 21 x 19 = 399 cells: the last 64-cell chunk of the per-scan marks is partial, and the beam ends in it.
  OccupancyGrid g(1.0, 21, 19, Eigen::Vector2d(0, 0));
  const double r = 20.2, a = 0;  // row 18: 20 free cells + 1 hit (cell 398, the last one)
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 0.5;
  T(1, 2) = 18.5;
  const float lh = float(std::log(0.7 / 0.3)), lm = float(std::log(0.4 / 0.6));
  const SensorModel m;  // OctoMap's clamping: log-odds about 3.5 and -2
  const float lmax = float(std::log(m.clamp_max / (1 - m.clamp_max))), lmin = float(std::log(m.clamp_min / (1 - m.clamp_min)));
  float hit = 0, miss = 0;
  for (int k = 0; k < 8; ++k) {
    std::uint64_t before = g.update_count();
    g.insert_scan(&r, &a, 1, T, 100.0);
    EXPECT_EQ(g.update_count() - before, 21u) << "scan " << k;
    hit = std::min(hit + lh, lmax);
    miss = std::max(miss + lm, lmin);
    const float* row = g.log_odds_data() + 18 * 21;
    EXPECT_EQ(row[20], hit) << "scan " << k;
    for (int i = 0; i < 20; ++i) ASSERT_EQ(row[i], miss) << "scan " << k << " cell " << i;
    for (int i = 21; i < 18 * 21; ++i) ASSERT_EQ(g.log_odds_data()[i], 0.f) << "scan " << k << " cell " << i;
    // A hit-only update in between (row 0, one new cell each time) must leave no mark behind.
    const double p[2] = {0.5 + k, 0.5};
    before = g.update_count();
    g.insert_points(p, 1);
    EXPECT_EQ(g.update_count() - before, 1u);
    EXPECT_EQ(g.log_odds_data()[k], lh);
  }
}

TEST(Grid, RollingInsertUpdatesTheSameCellsAsAFullResample) {
  // In rolling mode an insertion only copies the grid cells that show a changed buffer cell: after
  // every insertion the grid must equal a complete resample of the buffer.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 6; ++trial) {
    OccupancyGrid g(0.1 + 0.1 * trial, 12, 9 + trial, Eigen::Vector2d(-6, -4));
    const int W = g.width(), H = g.height();
    for (int s = 0; s < 12; ++s) {
      const double th = 0.4 * (U(rng) - 0.5);
      Eigen::Matrix3d M;
      M << std::cos(th), -std::sin(th), U(rng) - 0.5, std::sin(th), std::cos(th), U(rng) - 0.5, 0, 0, 1;
      g.move(M);
      const int n = 30 + int(300 * U(rng));
      std::vector<double> r(n), a(n);
      for (int i = 0; i < n; ++i) {
        a[i] = -M_PI + 2 * M_PI * U(rng);
        r[i] = 8 * U(rng);
      }
      g.insert_scan(r.data(), a.data(), n, Eigen::Matrix3d(Eigen::Matrix3d::Identity()), 30.0);
      if (s % 3 == 0) {
        const double p[4] = {4 * U(rng) - 2, 4 * U(rng) - 2, 4 * U(rng) - 2, 4 * U(rng) - 2};
        g.insert_points(p, 2);
      }
      const std::vector<float> L(g.log_odds_data(), g.log_odds_data() + W * H);
      const std::vector<uint8_t> O(g.observed_data(), g.observed_data() + W * H);
      g.resample_view_for_testing();
      for (int k = 0; k < W * H; ++k) {
        ASSERT_EQ(L[k], g.log_odds_data()[k]) << "trial " << trial << " scan " << s << " cell " << k;
        ASSERT_EQ(O[k], g.observed_data()[k]) << "trial " << trial << " scan " << s << " cell " << k;
      }
    }
  }
}

TEST(Grid, Avx2AndSse2KernelsGiveIdenticalGrids) {
  // The same scans into two grids, one allowed the AVX2 kernel of the update and one not (SSE2): the log-odds
  // bits, observed flags and update counts must be equal after every insertion. Grid widths that are not a
  // multiple of the 64-cell chunks, rolling moves, hit-only insertions, both sensor models' no-return rules.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 8; ++trial) {
    SensorModel m;
    m.clear_no_return = trial % 2 == 1;
    const double res = 0.05 + 0.04 * trial, w = 3 + 2 * trial, h = 2.5 + 1.5 * trial;
    OccupancyGrid a(res, w, h, Eigen::Vector2d(-w / 2, -h / 3), m), b(res, w, h, Eigen::Vector2d(-w / 2, -h / 3), m);
    const std::size_t cells = std::size_t(a.width()) * a.height();
    for (int s = 0; s < 15; ++s) {
      const int n = 1 + int(400 * U(rng));
      std::vector<double> r(n), ang(n);
      const double a0 = 6.3 * U(rng);
      for (int i = 0; i < n; ++i) {
        ang[i] = a0 + M_PI * i / n;
        const double k = U(rng);
        r[i] = k < 0.05 ? INFINITY : k < 0.08 ? 0.0 : 1.5 * w * U(rng);
      }
      const double th = 6.3 * U(rng);
      Eigen::Matrix3d T;
      T << std::cos(th), -std::sin(th), w * (U(rng) - 0.5), std::sin(th), std::cos(th), h * (U(rng) - 0.5), 0, 0, 1;
      if (trial % 3 == 2 && s == 7) {
        Eigen::Matrix3d M;
        M << std::cos(0.3), -std::sin(0.3), 0.4, std::sin(0.3), std::cos(0.3), -0.2, 0, 0, 1;
        a.move(M);
        b.move(M);
      }
      const double p[4] = {w * (U(rng) - 0.5), h * (U(rng) - 0.5), w * (U(rng) - 0.5), h * (U(rng) - 0.5)};
      for (OccupancyGrid* g : {&a, &b}) {
        OccupancyGrid::allow_avx2_for_testing(g == &a);
        g->insert_scan(r.data(), ang.data(), std::size_t(n), T, 2.0 * w);
        if (s % 4 == 3) g->insert_points(p, 2);
      }
      OccupancyGrid::allow_avx2_for_testing(true);
      ASSERT_EQ(a.update_count(), b.update_count()) << "trial " << trial << " scan " << s;
      ASSERT_EQ(0, std::memcmp(a.log_odds_data(), b.log_odds_data(), cells * sizeof(float))) << "trial " << trial << " scan " << s;
      ASSERT_EQ(0, std::memcmp(a.observed_data(), b.observed_data(), cells)) << "trial " << trial << " scan " << s;
    }
    EXPECT_GT(a.update_count(), 0u);
  }
}

TEST(Grid, RollingMoveHasNoDrift) {
  OccupancyGrid one(0.1, 8, 6, Eigen::Vector2d(-4, -3)), many(0.1, 8, 6, Eigen::Vector2d(-4, -3));
  std::vector<double> r(181), a(181);
  for (int i = 0; i < 181; ++i) {
    a[i] = -M_PI / 2 + M_PI * i / 180;
    r[i] = 2.0 + 0.7 * std::sin(3 * a[i]);
  }
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  one.insert_scan(r.data(), a.data(), r.size(), I, 30);
  many.insert_scan(r.data(), a.data(), r.size(), I, 30);
  // Total: rotate 0.3 rad and translate (0.537, -0.213); split into 100 equal steps.
  const double th = 0.3, tx = 0.537, ty = -0.213;
  auto se2 = [](double t, double x, double y) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    M << std::cos(t), -std::sin(t), x, std::sin(t), std::cos(t), y, 0, 0, 1;
    return M;
  };
  const Eigen::Matrix3d total = se2(th, tx, ty);
  one.move(total);
  // step^100 = total for a constant-twist step.
  Eigen::Matrix3d step = se2(th / 100, 0, 0);
  {
    // Solve step translation: total = step^100 -> use the SE(2) exponential.
    const double w = th, s = std::sin(w), c = std::cos(w);
    Eigen::Matrix2d V;
    V << s / w, -(1 - c) / w, (1 - c) / w, s / w;
    const Eigen::Vector2d rho = V.inverse() * Eigen::Vector2d(tx, ty);
    const double ws = w / 100, ss = std::sin(ws), cs = std::cos(ws);
    Eigen::Matrix2d Vs;
    Vs << ss / ws, -(1 - cs) / ws, (1 - cs) / ws, ss / ws;
    const Eigen::Vector2d ts = Vs * (rho / 100);
    step = se2(ws, ts.x(), ts.y());
  }
  Eigen::Matrix3d acc = Eigen::Matrix3d::Identity();
  for (int k = 0; k < 100; ++k) {
    many.move(step);
    acc = step * acc;
  }
  ASSERT_LT((acc - total).cwiseAbs().maxCoeff(), 1e-9);
  int diff = 0, occupied = 0;
  for (int i = 0; i < one.width() * one.height(); ++i) {
    if (one.log_odds_data()[i] != many.log_odds_data()[i]) ++diff;
    if (one.log_odds_data()[i] > 0) ++occupied;
  }
  EXPECT_GT(occupied, 20);
  EXPECT_LE(diff, 2) << "cells differ between one move and 100 small moves";
}

TEST(Grid, RejectsBadInput) {
  EXPECT_THROW(OccupancyGrid(0.0, 1, 1, Eigen::Vector2d(0, 0)), std::invalid_argument);
  EXPECT_THROW(OccupancyGrid(0.1, -1, 1, Eigen::Vector2d(0, 0)), std::invalid_argument);
  OccupancyGrid g(0.1, 1, 1, Eigen::Vector2d(0, 0));
  const double bad = std::nan(""), a = 0;
  EXPECT_THROW(g.insert_scan(&bad, &a, 1, Eigen::Matrix3d::Identity().eval(), 10), std::invalid_argument);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  S(0, 0) = 2;
  const double r = 1;
  EXPECT_THROW(g.insert_scan(&r, &a, 1, S, 10), std::invalid_argument);
}

TEST(Grid, GrowRegionStopsAtCurb) {
  const int W = 10, H = 4;
  std::vector<float> h(W * H, 0.f);
  for (int y = 0; y < H; ++y)
    for (int x = 6; x < W; ++x) h[y * W + x] = 0.15f;  // curb at x = 6
  std::vector<uint8_t> seeds(W * H, 0), out(W * H);
  seeds[0] = 1;
  holoscene::grid::grow_region(h.data(), seeds.data(), W, H, 0.05, out.data());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) EXPECT_EQ(out[y * W + x], x < 6 ? 1 : 0) << x << "," << y;
}

TEST(OctoMap, RoundTripThroughBinaryFile) {
  OctoMap3D m(0.1);
  std::vector<double> pts;
  for (int i = 0; i < 50; ++i) pts.insert(pts.end(), {2.0, -1.0 + 0.04 * i, 0.35});
  m.insert_cloud(pts.data(), 50, Eigen::Vector3d(0, 0, 0.35), 10.0);
  const std::string path = std::string(::testing::TempDir()) + "/holoscene_grid_roundtrip.bt";
  m.write(path);
  OctoMap3D back = OctoMap3D::load(path);
  EXPECT_EQ(back.num_leaves(), m.num_leaves());
  EXPECT_DOUBLE_EQ(back.resolution(), 0.1);
  const auto occ_a = m.occupancy(pts.data(), 50), occ_b = back.occupancy(pts.data(), 50);
  for (int i = 0; i < 50; ++i) {
    EXPECT_GT(occ_a[i], 0.5);
    EXPECT_NEAR(occ_a[i], occ_b[i], 1e-6);
  }
  std::remove(path.c_str());
  EXPECT_THROW(OctoMap3D::load(path), std::runtime_error);
}

// insert_cloud (bitmap ray casting, lazy updates) against OctoMap's own insertPointCloud.
TEST(OctoMap, FastInsertionEqualsOctoMapsOwn) {
  OctoMap3D fast(0.1), ref(0.1);
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> r(0.3, 6.0);
  for (int k = 0; k < 3; ++k) {
    std::vector<double> pts;
    for (int i = 0; i < 800; ++i) {
      Eigen::Vector3d dir(g(rng), g(rng), g(rng));
      const Eigen::Vector3d p = Eigen::Vector3d(0.1 * k, 0, 0.5) + dir.normalized() * r(rng);
      pts.insert(pts.end(), {p.x(), p.y(), p.z()});
    }
    const Eigen::Vector3d o(0.1 * k, 0, 0.5);
    fast.insert_cloud(pts.data(), 800, o, 4.0);
    ref.insert_cloud_octomap(pts.data(), 800, o, 4.0);
  }
  auto sorted = [](std::vector<double> v) {
    std::vector<std::array<double, 3>> p(v.size() / 3);
    for (size_t i = 0; i < p.size(); ++i) p[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
    std::sort(p.begin(), p.end());
    return p;
  };
  const auto occ = sorted(fast.occupied_centers()), fr = sorted(fast.free_centers());
  EXPECT_GT(occ.size(), 500u);
  EXPECT_EQ(occ, sorted(ref.occupied_centers()));
  EXPECT_EQ(fr, sorted(ref.free_centers()));
  std::vector<double> flat;
  for (const auto& p : fr) flat.insert(flat.end(), p.begin(), p.end());
  EXPECT_EQ(fast.occupancy(flat.data(), fr.size()), ref.occupancy(flat.data(), fr.size()));
}
