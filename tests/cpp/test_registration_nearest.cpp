// The exact shortcuts of ICP's correspondence and normal searches against brute force and the kd-tree: the
// ordered-scan search (OrderedNearest2D), the grid's k nearest and clearance queries, and the target's normals.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "holoscene/registration/icp2d.hpp"
#include "holoscene/registration/kdtree2d.hpp"
#include "holoscene/registration/nearest_grid2d.hpp"

using namespace holoscene::registration;

namespace {

double d2_of(const std::vector<double>& xy, std::size_t j, double qx, double qy) {
  const double dx = xy[2 * j] - qx, dy = xy[2 * j + 1] - qy;
  return dx * dx + dy * dy;
}

// Clouds that exercise the shortcuts and their fall-backs: a scan-ordered ring with noise (rows are neighbours),
// the same ring shuffled (rows say nothing), points on a 0.1 m lattice (exact distance ties everywhere), a cloud
// with duplicated points, and a sparse one with a far outlier.
std::vector<std::vector<double>> clouds(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 0.01);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::vector<std::vector<double>> out;
  std::vector<double> ring;
  for (int i = 0; i < 720; ++i) {
    const double a = i * 2 * M_PI / 720, r = 4.0 + (i / 90 % 2 ? 1.5 : 0.0);  // depth jumps every 90 beams
    ring.insert(ring.end(), {r * std::cos(a) + g(rng), r * std::sin(a) + g(rng)});
  }
  out.push_back(ring);
  std::vector<int> perm(ring.size() / 2);
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<int>(i);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<double> shuffled;
  for (int i : perm) shuffled.insert(shuffled.end(), {ring[2 * i], ring[2 * i + 1]});
  out.push_back(shuffled);
  std::uniform_int_distribution<int> cell(0, 14);
  std::vector<double> lattice;
  for (int i = 0; i < 150; ++i) lattice.insert(lattice.end(), {0.1 * cell(rng), 0.1 * cell(rng)});
  out.push_back(lattice);
  std::vector<double> dup;
  for (int i = 0; i < 100; ++i) dup.insert(dup.end(), {u(rng), u(rng)});
  for (int i = 0; i < 40; ++i) dup.insert(dup.end(), {dup[4 * i], dup[4 * i + 1]});
  out.push_back(dup);
  std::vector<double> sparse;
  for (int i = 0; i < 12; ++i) sparse.insert(sparse.end(), {u(rng), u(rng)});
  sparse.insert(sparse.end(), {300.0, -200.0});
  out.push_back(sparse);
  return out;
}

}  // namespace

// OrderedNearest2D returns exactly what the plain warm-started grid search returns (row and distance, ties
// included), from any start row, with or without a previous match, for several gates, with its clearance cache
// kept across queries.
TEST(OrderedNearest2D, EqualsTheWarmStartedGridSearch) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (const auto& xy : clouds(rng)) {
    const std::size_t n = xy.size() / 2;
    const NearestGrid2D grid(xy.data(), n);
    std::uniform_int_distribution<int> row(-1, static_cast<int>(n) - 1);
    for (double gate : {0.05, 0.5, 3.0}) {
      const double max_d2 = gate * gate;
      std::vector<double> cache;
      OrderedNearest2D search(xy.data(), n, grid, max_d2, &cache);
      for (int t = 0; t < 3000; ++t) {
        const std::size_t near = static_cast<std::size_t>(std::max(0, row(rng)));
        // Queries near the points (lattice queries on the lattice too, for exact ties), and some far away.
        double qx = xy[2 * near] + (t % 7 == 0 ? 20.0 : jitter(rng)), qy = xy[2 * near + 1] + jitter(rng);
        if (t % 5 == 0) qx = std::round(qx * 20) / 20, qy = std::round(qy * 20) / 20;
        const std::int64_t start = row(rng), prev = t % 3 ? row(rng) : start;
        const double d2p = prev >= 0 ? d2_of(xy, static_cast<std::size_t>(prev), qx, qy)
                                     : std::numeric_limits<double>::infinity();
        double want_d2;
        std::int64_t want = grid.nearest(qx, qy, std::min(max_d2, d2p), &want_d2);
        if (want < 0 && prev >= 0 && d2p < max_d2) want = prev, want_d2 = d2p;
        double got_d2;
        const std::int64_t got = search.nearest(qx, qy, start, prev, &got_d2);
        ASSERT_EQ(got, want) << "query " << t << " gate " << gate;
        if (want >= 0) ASSERT_EQ(got_d2, want_d2);
      }
    }
  }
}

// The grid's k nearest within a bound and its clearance query against brute force; bounds with a few and with
// many (> 48: the insertion-sort path) points inside.
TEST(NearestGrid2D, KNearestAndClearanceMatchBruteForce) {
  std::mt19937 rng(8);
  int few = 0, many = 0;
  std::uniform_real_distribution<double> ub(0.0, 2.0);
  for (const auto& xy : clouds(rng)) {
    const std::size_t n = xy.size() / 2;
    const NearestGrid2D grid(xy.data(), n);
    std::uniform_int_distribution<int> row(0, static_cast<int>(n) - 1);
    for (int t = 0; t < 500; ++t) {
      const std::size_t i = static_cast<std::size_t>(row(rng));
      const double qx = xy[2 * i] + 0.1 * ub(rng), qy = xy[2 * i + 1], bound = ub(rng) * ub(rng);
      std::vector<double> all;
      for (std::size_t j = 0; j < n; ++j)
        if (d2_of(xy, j, qx, qy) <= bound) all.push_back(d2_of(xy, j, qx, qy));
      std::sort(all.begin(), all.end());
      (all.size() > 48 ? many : few) += 1;
      const int k = 1 + t % 9;
      std::int64_t idx[9];
      double d2[9];
      const int found = grid.nearest_k(qx, qy, bound, k, idx, d2);
      ASSERT_EQ(found, std::min<int>(k, static_cast<int>(all.size())));
      for (int j = 0; j < found; ++j) {
        ASSERT_EQ(d2[j], all[j]);
        ASSERT_EQ(d2_of(xy, static_cast<std::size_t>(idx[j]), qx, qy), d2[j]);
      }
      const std::uint32_t lo = static_cast<std::uint32_t>(i > 0 ? i - 1 : 0), hi = static_cast<std::uint32_t>(i + 1);
      double want = bound;
      for (std::size_t j = 0; j < n; ++j)
        if (j < lo || j > hi) want = std::min(want, d2_of(xy, j, qx, qy));
      ASSERT_EQ(grid.min_d2_outside(qx, qy, bound, lo, hi), want);
    }
  }
  EXPECT_GT(few, 100);
  EXPECT_GT(many, 100);
}

// The target's normals come from the grid's k nearest (the kd-tree only on distance ties): they equal, bit for
// bit, the PCA of the kd-tree's k nearest; its clearances are lower bounds of the true ones.
TEST(ICP2DTarget, NormalsEqualTheKdTreePcaAndClearancesAreLowerBounds) {
  std::mt19937 rng(9);
  for (const auto& xy : clouds(rng)) {
    const std::size_t n = xy.size() / 2;
    const KdTree2D tree(xy.data(), n);
    for (int k : {3, 8, 20}) {
      const ICP2DTarget target(xy.data(), n, k);
      for (std::size_t i = 0; i < n; ++i) {
        std::int64_t idx[64];
        double d2[64];
        const int found = tree.knn(Eigen::Vector2d(xy[2 * i], xy[2 * i + 1]), k, idx, d2);
        if (found < 3) continue;
        double mx = 0, my = 0;
        for (int j = 0; j < found; ++j) mx += xy[2 * idx[j]], my += xy[2 * idx[j] + 1];
        mx /= found;
        my /= found;
        double a = 0, b = 0, c = 0;
        for (int j = 0; j < found; ++j) {
          const double dx = xy[2 * idx[j]] - mx, dy = xy[2 * idx[j] + 1] - my;
          a += dx * dx, b += dx * dy, c += dy * dy;
        }
        // The normal is a function of (a, b, c) alone: equal sums give equal normals. Check it through the
        // eigen-decomposition's defining property with the target's normal, exactly reproducible only if the
        // sums (and so the neighbour lists in order) were the same.
        const double tr = a + c, det = a * c - b * b;
        const double lmax = tr / 2.0 + std::sqrt(std::max(0.0, tr * tr / 4.0 - det));
        Eigen::Vector2d vmax = std::abs(b) > 1e-300 ? Eigen::Vector2d(b, lmax - a)
                                                    : (a >= c ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1));
        vmax = vmax.norm() > 0 ? Eigen::Vector2d(vmax / vmax.norm()) : Eigen::Vector2d(1, 0);
        ASSERT_EQ(target.normal(i).x(), -vmax.y()) << i;
        ASSERT_EQ(target.normal(i).y(), vmax.x()) << i;
      }
      for (std::size_t i = 0; i < n; ++i) {
        double h = std::numeric_limits<double>::infinity();
        for (std::size_t j = 0; j < n; ++j)
          if (j + 1 < i || j > i + 1) h = std::min(h, d2_of(xy, j, xy[2 * i], xy[2 * i + 1]));
        ASSERT_LE(target.clearance()[i], h) << i;
      }
    }
  }
}
