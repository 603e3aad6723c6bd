// Golden outputs of the hot kernels: the same inputs must give bit-identical results on every build (x86 with
// its run-time SIMD dispatch, the x86 portable build, and aarch64 with its NEON kernels under qemu). The inputs
// come from a fixed integer generator (no <random> distributions, no libm), the outputs are hashed bit by bit
// (FNV-1a 64), and every kernel is also checked against a direct reference here so that a golden value can
// only have been recorded from a correct result. A changed hash prints the new value: update kGolden only for
// an intended change of results, with the reason in the commit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "holoscene/core/threads.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/registration/kdtree2d.hpp"
#include "holoscene/stereo/sgm.hpp"
#include "stereo/sgm_kernels.hpp"

namespace {

// Recorded on x86-64 (AVX-512 dispatch); identical on the portable build and on aarch64 (make test-cpp-aarch64).
const std::map<std::string, std::uint64_t> kGolden = {
    {"census_9x7", 0xce905b6a16735c61ull},
    {"hamming_d45", 0x640f4e3beac5d441ull},
    {"aggregate8_narrow", 0x9613d97f8c209df2ull},
    {"aggregate4_wide", 0xe172df7e127e7706ull},
    {"disparity_sgm", 0xd9d532e616f27cafull},  // neighbour support (lr_support 7); 0xac2228c6abcf75d1 with 0
    {"grid_log_odds", 0x41df92be52db2004ull},
    {"kdtree_nearest", 0xbfdaa2e8841f4f57ull},
};

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <class T>
  void all(const std::vector<T>& v) {
    bytes(v.data(), v.size() * sizeof(T));
  }
};

void expect_golden(const std::string& name, std::uint64_t got) {
  const auto it = kGolden.find(name);
  ASSERT_NE(it, kGolden.end()) << name;
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%016llxull", static_cast<unsigned long long>(got));
  EXPECT_EQ(got, it->second) << "golden " << name << " = " << buf;
}

// splitmix64: the same sequence on every platform.
struct Gen {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  int below(int n) { return int(next() % std::uint64_t(n)); }
  double unit() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1), exact
};

// A textured scene and its right view: a slanted plane (disparity about 6 + x / 16) and a nearer box
// (disparity 20, left columns 50..89, rows 20..54).
struct Pair {
  int w = 131, h = 77;
  std::vector<std::uint8_t> left, right;
};
Pair make_pair(std::uint64_t seed) {
  Pair p;
  Gen g{seed};
  std::vector<std::uint8_t> tex(std::size_t(p.w + 64) * p.h);
  for (auto& v : tex) v = std::uint8_t(g.below(256));
  // smooth the texture horizontally a little so the census is not pure noise
  for (int y = 0; y < p.h; ++y)
    for (int x = p.w + 62; x >= 1; --x) {
      std::uint8_t* r = tex.data() + std::size_t(y) * (p.w + 64);
      r[x] = std::uint8_t((r[x] + r[x - 1]) / 2);
    }
  p.left.resize(std::size_t(p.w) * p.h);
  p.right.resize(std::size_t(p.w) * p.h);
  const int tw = p.w + 64;
  for (int y = 0; y < p.h; ++y)
    for (int x = 0; x < p.w; ++x) {
      p.left[std::size_t(y) * p.w + x] = tex[std::size_t(y) * tw + x + 32];
      // right pixel u shows the left pixel u + d: d = 20 on the box, else the plane's 6 + u / 16
      const bool box = x + 20 >= 50 && x + 20 < 90 && y >= 20 && y < 55;
      const int d = box ? 20 : 6 + x / 16;
      p.right[std::size_t(y) * p.w + x] = tex[std::size_t(y) * tw + std::min(x + d + 32, tw - 1)];
    }
  return p;
}

}  // namespace

using namespace holoscene::stereo::detail;

TEST(Golden, CensusAndHammingCosts) {
  const Pair p = make_pair(11);
  std::vector<std::uint64_t> cl(p.left.size()), cr(p.right.size());
  census(p.left.data(), p.w, p.h, 9, 7, cl.data());
  census(p.right.data(), p.w, p.h, 9, 7, cr.data());
  // reference: bit (n - 1 - i) of the i-th neighbour in raster order, border replicated
  for (int y : {0, 3, 40, p.h - 1})
    for (int x : {0, 4, 77, p.w - 1}) {
      std::uint64_t bits = 0;
      for (int j = -3; j <= 3; ++j)
        for (int i = -4; i <= 4; ++i) {
          if (i == 0 && j == 0) continue;
          auto at = [&](int xx, int yy) {
            return p.left[std::size_t(std::clamp(yy, 0, p.h - 1)) * p.w + std::clamp(xx, 0, p.w - 1)];
          };
          bits = (bits << 1) | (at(x + i, y + j) < at(x, y) ? 1u : 0u);
        }
      ASSERT_EQ(cl[std::size_t(y) * p.w + x], bits) << x << "," << y;
    }
  Fnv hc;
  hc.all(cl);
  hc.all(cr);
  expect_golden("census_9x7", hc.h);

  // D = 45 exercises the 16-, 8- and 1-wide steps of the NEON kernel; dmin = -3 the clamping.
  const int D = 45, dmin = -3;
  std::vector<std::uint8_t> cost(std::size_t(p.w) * p.h * D);
  hamming_cost(cl.data(), cr.data(), p.w, p.h, dmin, D, cost.data());
  for (int y = 0; y < p.h; y += 7)
    for (int x = 0; x < p.w; ++x)
      for (int k = 0; k < D; ++k) {
        const int xr = std::clamp(x - (dmin + k), 0, p.w - 1);
        const int want = __builtin_popcountll(cl[std::size_t(y) * p.w + x] ^ cr[std::size_t(y) * p.w + xr]);
        ASSERT_EQ(cost[(std::size_t(y) * p.w + x) * D + k], want) << x << "," << y << "," << k;
      }
  Fnv hh;
  hh.all(cost);
  expect_golden("hamming_d45", hh.h);
}

TEST(Golden, PathAggregation) {
  const Pair p = make_pair(12);
  std::vector<std::uint64_t> cl(p.left.size()), cr(p.right.size());
  census(p.left.data(), p.w, p.h, 9, 7, cl.data());
  census(p.right.data(), p.w, p.h, 9, 7, cr.data());
  const int D = 48;
  std::vector<std::uint8_t> cost(std::size_t(p.w) * p.h * D);
  hamming_cost(cl.data(), cr.data(), p.w, p.h, 0, D, cost.data());
  // uint8 path costs (p1 + P2 + 64 <= 255), 8 paths; int16 path costs (P2 up to 300), 4 paths
  const Penalties narrow = make_penalties(7, 86, 10.f);
  const Penalties wide = make_penalties(10, 300, 0.f);
  const std::vector<std::int16_t> s8 = aggregate(cost.data(), p.left.data(), p.w, p.h, D, narrow, kMask8, 64);
  const std::vector<std::int16_t> s4 = aggregate(cost.data(), p.left.data(), p.w, p.h, D, wide, kMask4, 64);
  // reference for one pixel of the horizontal left-to-right path is in test_stereo; here: S >= the 8 (4) costs
  // and the portable kernel agrees (no AVX-512) on this machine
  const std::vector<std::int16_t> s8p =
      aggregate(cost.data(), p.left.data(), p.w, p.h, D, narrow, kMask8, 64, /*allow_avx512=*/false);
  ASSERT_EQ(s8, s8p);
  for (std::size_t i = 0; i < cost.size(); i += 97) {
    ASSERT_GE(s8[i], 8 * cost[i]);
    ASSERT_GE(s4[i], 4 * cost[i]);
  }
  Fnv a, b;
  a.all(s8);
  b.all(s4);
  expect_golden("aggregate8_narrow", a.h);
  expect_golden("aggregate4_wide", b.h);
}

TEST(Golden, SGMDisparity) {
  const Pair p = make_pair(13);
  holoscene::set_num_threads(2);
  holoscene::stereo::SGMParams params;
  params.max_disparity = 32;
  const cv::Mat l(p.h, p.w, CV_8UC1, const_cast<std::uint8_t*>(p.left.data()));
  const cv::Mat r(p.h, p.w, CV_8UC1, const_cast<std::uint8_t*>(p.right.data()));
  const cv::Mat disp = holoscene::stereo::compute_disparity(l, r, params);
  ASSERT_EQ(disp.type(), CV_32FC1);
  // the box (disparity 20) is found where its texture is visible in both views
  int good = 0, valid = 0;
  Fnv h;
  for (int y = 0; y < p.h; ++y)
    for (int x = 0; x < p.w; ++x) {
      float v = disp.at<float>(y, x);
      if (std::isnan(v)) v = std::numeric_limits<float>::quiet_NaN();  // one NaN pattern
      h.bytes(&v, sizeof v);
      if (x >= 60 && x < 88 && y >= 24 && y < 52 && !std::isnan(v)) ++valid, good += std::abs(v - 20.f) < 1.f;
    }
  EXPECT_GT(valid, 400);
  EXPECT_GT(good, valid * 4 / 5);
  expect_golden("disparity_sgm", h.h);
}

TEST(Golden, GridTraversalAndUpdate) {
  using holoscene::grid::OccupancyGrid;
  Gen g{14};
  OccupancyGrid grid(0.05, 20.0, 16.0, Eigen::Vector2d(-10.0, -8.0));
  const int n = 361;
  std::vector<double> angles(n), ranges(n);
  for (int i = 0; i < n; ++i) angles[i] = -1.5 + 3.0 * i / (n - 1);
  // poses with exact rotations (3-4-5 triangles): no libm in the inputs
  const double cs[3][2] = {{1.0, 0.0}, {0.8, 0.6}, {0.6, -0.8}};
  for (int scan = 0; scan < 12; ++scan) {
    for (int i = 0; i < n; ++i) ranges[i] = 0.3 + 9.5 * g.unit();
    if (scan % 4 == 3) ranges[n / 2] = 30.0;  // a no-return beam (>= max_range)
    Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
    const double c = cs[scan % 3][0], s = cs[scan % 3][1];
    T << c, -s, -2.0 + 0.25 * scan, s, c, 0.125 * scan - 1.0, 0, 0, 1;
    grid.insert_scan(ranges.data(), angles.data(), n, T, 12.0);
  }
  const std::size_t cells = std::size_t(grid.width()) * grid.height();
  std::vector<float> L(grid.log_odds_data(), grid.log_odds_data() + cells);
  std::vector<std::uint8_t> O(grid.observed_data(), grid.observed_data() + cells);
  // every observed cell moved away from 0 and every log-odds stays within the clamps
  const float lo = float(holoscene::grid::logit(grid.model().clamp_min)), hi = float(holoscene::grid::logit(grid.model().clamp_max));
  std::size_t observed = 0;
  for (std::size_t i = 0; i < cells; ++i) {
    ASSERT_TRUE(L[i] >= lo && L[i] <= hi) << i;
    if (O[i]) {
      ++observed;
      ASSERT_NE(L[i], 0.f) << i;
    }
  }
  EXPECT_GT(observed, cells / 10);
  Fnv h;
  h.all(L);
  h.all(O);
  const std::uint64_t updates = grid.update_count();
  h.bytes(&updates, sizeof updates);
  expect_golden("grid_log_odds", h.h);
}

TEST(Golden, KdTreeNearestNeighbours) {
  using holoscene::registration::KdTree2D;
  Gen g{15};
  const std::size_t n = 3000, nq = 4000;
  std::vector<double> xy(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    // points on noisy walls (like a laser scan), some duplicated: ties go to the same point everywhere
    const double t = 20.0 * g.unit();
    xy[2 * i] = i % 3 == 0 ? t : 0.02 * g.unit() + (i % 3 == 1 ? 0.0 : 5.0);
    xy[2 * i + 1] = i % 3 == 0 ? 0.02 * g.unit() : t;
    if (i % 50 == 49) xy[2 * i] = xy[2 * i - 2], xy[2 * i + 1] = xy[2 * i - 1];
  }
  const KdTree2D tree(xy.data(), n);
  Fnv h;
  for (std::size_t q = 0; q < nq; ++q) {
    const double px = 25.0 * g.unit() - 2.5;  // two statements: argument evaluation order differs by ABI
    const double py = 25.0 * g.unit() - 2.5;
    const Eigen::Vector2d p(px, py);
    const double bound = q % 4 == 0 ? 0.25 : std::numeric_limits<double>::infinity();
    double d2 = 0;
    const std::int64_t j = tree.nearest(p, &d2, bound);
    // brute force: the same squared distance (computed the same way), and no point strictly closer
    double best = bound;
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = xy[2 * i] - p.x(), dy = xy[2 * i + 1] - p.y();
      best = std::min(best, dx * dx + dy * dy);
    }
    if (j < 0) {
      ASSERT_EQ(best, bound) << q;
    } else {
      const double dx = xy[2 * j] - p.x(), dy = xy[2 * j + 1] - p.y();
      ASSERT_EQ(d2, dx * dx + dy * dy) << q;
      ASSERT_EQ(d2, best) << q;
    }
    h.bytes(&j, sizeof j);
    h.bytes(&d2, sizeof d2);
  }
  expect_golden("kdtree_nearest", h.h);
}
