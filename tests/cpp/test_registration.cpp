// Tests of the registration module: kd-tree against brute force, ICP against known SE(2) transforms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

#include "holoscene/registration/icp2d.hpp"
#include "holoscene/registration/kdtree2d.hpp"
#include "holoscene/registration/nearest_grid2d.hpp"
#include "holoscene/registration/voxel2d.hpp"

using namespace holoscene::registration;

namespace {

std::vector<Eigen::Vector2d> random_points(int n, std::mt19937& rng, double lo = -10, double hi = 10) {
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<Eigen::Vector2d> p(n);
  for (auto& v : p) v = Eigen::Vector2d(u(rng), u(rng));
  return p;
}

// A 10 x 6 m room outline with a box inside, sampled every `step` metres, plus noise.
std::vector<Eigen::Vector2d> room(double step, double noise, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, noise);
  std::vector<Eigen::Vector2d> pts;
  auto seg = [&](Eigen::Vector2d a, Eigen::Vector2d b) {
    const int k = static_cast<int>((b - a).norm() / step);
    for (int i = 0; i < k; ++i) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / k);
      pts.emplace_back(p.x() + g(rng), p.y() + g(rng));
    }
  };
  seg({-5, -3}, {5, -3});
  seg({5, -3}, {5, 3});
  seg({5, 3}, {-5, 3});
  seg({-5, 3}, {-5, -3});
  seg({1, -1}, {2, -1});
  seg({2, -1}, {2, 0.5});
  seg({2, 0.5}, {1, 0.5});
  seg({1, 0.5}, {1, -1});
  seg({-3, 1}, {-2.2, 1.8});
  return pts;
}

std::vector<Eigen::Vector2d> transform_points(const Eigen::Matrix3d& T, const std::vector<Eigen::Vector2d>& p) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& v : p) out.push_back(T.topLeftCorner<2, 2>() * v + T.topRightCorner<2, 1>());
  return out;
}

double angle_of(const Eigen::Matrix3d& T) { return std::atan2(T(1, 0), T(0, 0)); }

}  // namespace

TEST(KdTree2D, NearestMatchesBruteForce) {
  std::mt19937 rng(1);
  for (int n : {1, 2, 7, 100, 2000}) {
    auto pts = random_points(n, rng);
    KdTree2D tree(pts, 4);
    ASSERT_EQ(tree.size(), static_cast<std::size_t>(n));
    for (const auto& q : random_points(300, rng, -12, 12)) {
      double best = 1e300;
      int bi = -1;
      for (int i = 0; i < n; ++i) {
        const double d = (pts[i] - q).squaredNorm();
        if (d < best) best = d, bi = i;
      }
      double d2;
      const auto j = tree.nearest(q, &d2);
      ASSERT_GE(j, 0);
      EXPECT_DOUBLE_EQ(d2, best);
      EXPECT_DOUBLE_EQ((pts[j] - q).squaredNorm(), (pts[bi] - q).squaredNorm());
      // Gated query: found iff the brute-force nearest is inside the gate.
      const double gate = 0.25;
      const auto jg = tree.nearest(q, &d2, gate);
      EXPECT_EQ(jg >= 0, best < gate);
    }
  }
}

TEST(KdTree2D, KnnMatchesBruteForce) {
  std::mt19937 rng(2);
  auto pts = random_points(500, rng);
  // duplicates must not break the tree
  for (int i = 0; i < 20; ++i) pts.push_back(pts[i]);
  KdTree2D tree(pts);
  for (const auto& q : random_points(100, rng)) {
    std::vector<double> d(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) d[i] = (pts[i] - q).squaredNorm();
    std::sort(d.begin(), d.end());
    std::int64_t idx[9];
    double dd[9];
    ASSERT_EQ(tree.knn(q, 9, idx, dd), 9);
    for (int j = 0; j < 9; ++j) {
      EXPECT_DOUBLE_EQ(dd[j], d[j]);
      EXPECT_DOUBLE_EQ((pts[idx[j]] - q).squaredNorm(), d[j]);
    }
  }
}

// The ICP correspondence grid returns the brute-force nearest point strictly inside any bound, on uniform clouds,
// on line-like scans (cells sized from the consecutive spacing), on a cloud whose bounding box forces the cell
// budget, with duplicates, and for queries far outside the grid.
TEST(NearestGrid2D, BoundedNearestMatchesBruteForce) {
  std::mt19937 rng(3);
  std::vector<std::vector<Eigen::Vector2d>> clouds;
  for (int n : {1, 2, 7, 100, 2000}) clouds.push_back(random_points(n, rng));
  clouds.push_back(room(0.02, 0.005, rng));
  auto spread = random_points(50, rng, -0.5, 0.5);
  spread.emplace_back(5000.0, -3000.0);  // one far point: the cell budget, not the spacing, sets the cell size
  clouds.push_back(spread);
  auto dup = random_points(30, rng);
  for (int i = 0; i < 30; ++i) dup.push_back(dup[i]);
  clouds.push_back(dup);
  std::uniform_real_distribution<double> ub(1e-6, 4.0);
  for (const auto& pts : clouds) {
    std::vector<double> xy;
    for (const auto& p : pts) xy.insert(xy.end(), {p.x(), p.y()});
    NearestGrid2D grid(xy.data(), pts.size());
    ASSERT_EQ(grid.size(), pts.size());
    ASSERT_LE(static_cast<double>(grid.cell_size()), 1e9);
    auto queries = random_points(300, rng, -12, 12);
    queries.emplace_back(1e6, 1e6);
    for (const auto& q : queries) {
      const double bound = ub(rng) * ub(rng);
      double best = bound;
      for (const auto& p : pts) best = std::min(best, (p - q).squaredNorm());
      double d2;
      const auto j = grid.nearest(q.x(), q.y(), bound, &d2);
      if (best < bound) {
        ASSERT_GE(j, 0);
        EXPECT_DOUBLE_EQ(d2, best);
        EXPECT_DOUBLE_EQ((pts[j] - q).squaredNorm(), best);
      } else {
        EXPECT_EQ(j, -1);
      }
    }
  }
  const NearestGrid2D empty;
  double d2;
  EXPECT_EQ(empty.nearest(0, 0, 1.0, &d2), -1);
}

TEST(Voxel2D, FirstPointOfEveryCellMatchesAMapOfCells) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (double voxel : {0.05, 0.7}) {
    std::vector<double> xy;
    for (int i = 0; i < 3000; ++i) xy.push_back(u(rng));
    for (int i = 0; i < 200; ++i) xy.push_back(std::round(u(rng)) * voxel);  // on cell edges
    const std::size_t n = xy.size() / 2;
    std::map<std::pair<long long, long long>, std::size_t> first;
    for (std::size_t i = 0; i < n; ++i)
      first.emplace(std::make_pair(static_cast<long long>(std::floor(xy[2 * i] / voxel)),
                                   static_cast<long long>(std::floor(xy[2 * i + 1] / voxel))), i);
    std::vector<std::size_t> want;
    for (const auto& kv : first) want.push_back(kv.second);
    std::sort(want.begin(), want.end());
    EXPECT_EQ(voxel_first_indices(xy.data(), n, voxel), want);
  }
  const double bad[4] = {0.0, 0.0, NAN, 1.0};
  EXPECT_THROW(voxel_first_indices(bad, 2, 0.05), std::invalid_argument);
  EXPECT_THROW(voxel_first_indices(bad, 1, 0.0), std::invalid_argument);
}

TEST(KdTree2D, RejectsNonFinite) {
  std::vector<Eigen::Vector2d> pts = {{0, 0}, {1, NAN}};
  EXPECT_THROW(KdTree2D tree(pts), std::invalid_argument);
}

class ICPMethods : public ::testing::TestWithParam<ICPMethod> {};

TEST_P(ICPMethods, RecoversKnownTransformWithNoiseAndPartialOverlap) {
  std::mt19937 rng(3);
  const auto target = room(0.02, 0.005, rng);
  const Eigen::Matrix3d T_true = se2(0.3, -0.2, 0.12);  // T_target_source
  // source = the room seen from the moved pose, dropping a part (partial overlap) and adding clutter.
  auto src_full = transform_points(T_true.inverse(), room(0.02, 0.005, rng));
  std::vector<Eigen::Vector2d> source;
  for (const auto& p : src_full)
    if (p.x() < 3.0) source.push_back(p);  // the far wall segment is out of view
  std::uniform_real_distribution<double> u(-4, 4);
  for (int i = 0; i < 60; ++i) source.emplace_back(u(rng), u(rng) * 0.6);  // clutter not in the target
  ICP2DConfig c;
  c.method = GetParam();
  c.max_correspondence_distance = 1.0;
  c.trim_fraction = 0.9;
  c.max_iterations = 100;
  c.tolerance_translation = 1e-6;
  c.tolerance_rotation = 1e-6;
  auto r = icp2d(source, target, Eigen::Matrix3d::Identity(), c);
  EXPECT_TRUE(r.converged) << r.status;
  EXPECT_NEAR(r.T_target_source(0, 2), 0.3, 0.01);
  EXPECT_NEAR(r.T_target_source(1, 2), -0.2, 0.01);
  EXPECT_NEAR(angle_of(r.T_target_source), 0.12, 0.003);
  EXPECT_GT(r.inlier_ratio, 0.5);
  EXPECT_LT(r.rmse, 0.05);
}

INSTANTIATE_TEST_SUITE_P(Both, ICPMethods, ::testing::Values(ICPMethod::PointToPoint, ICPMethod::PointToLine));

TEST(ICP2D, NoOverlapIsNotConverged) {
  std::mt19937 rng(4);
  const auto target = room(0.05, 0.0, rng);
  const auto source = transform_points(se2(100, 50, 0.3), room(0.05, 0.0, rng));
  for (auto m : {ICPMethod::PointToPoint, ICPMethod::PointToLine}) {
    ICP2DConfig c;
    c.method = m;
    auto r = icp2d(source, target, Eigen::Matrix3d::Identity(), c);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.num_inliers, 0);
    EXPECT_FALSE(r.status.empty());
  }
}

TEST(ICP2D, TooFewPointsIsNotConverged) {
  std::mt19937 rng(5);
  const auto target = room(0.05, 0.0, rng);
  std::vector<Eigen::Vector2d> source = {{-5, 0}, {0, 3}, {5, 1}, {0, -3}};
  ICP2DConfig c;
  auto r = icp2d(source, target, Eigen::Matrix3d::Identity(), c);
  EXPECT_FALSE(r.converged);
  EXPECT_LT(r.num_inliers, c.min_inliers);
}

TEST(ICP2D, StraightWallIsDegenerateForPointToLine) {
  std::vector<Eigen::Vector2d> wall;
  for (int i = 0; i < 300; ++i) wall.emplace_back(-3.0 + 0.02 * i, 2.0);
  const auto source = transform_points(se2(0.2, 0.05, 0.0).inverse(), wall);
  ICP2DConfig c;
  c.method = ICPMethod::PointToLine;
  auto r = icp2d(source, wall, Eigen::Matrix3d::Identity(), c);
  EXPECT_FALSE(r.converged) << r.status;
  EXPECT_LT(r.degeneracy, c.min_degeneracy);
}

TEST(ICP2D, ValidatesInputs) {
  std::mt19937 rng(6);
  const auto target = room(0.05, 0.0, rng);
  ICP2DConfig c;
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(0, 0) = 2.0;  // a scaling, not rigid
  EXPECT_THROW(icp2d(target, target, bad, c), std::invalid_argument);
  c.trim_fraction = 0.0;
  EXPECT_THROW(icp2d(target, target, Eigen::Matrix3d::Identity(), c), std::invalid_argument);
  c = ICP2DConfig();
  std::vector<Eigen::Vector2d> nan_src = {{0, NAN}};
  EXPECT_THROW(icp2d(nan_src, target, Eigen::Matrix3d::Identity(), c), std::invalid_argument);
  EXPECT_THROW(icp2d(std::vector<Eigen::Vector2d>{}, target, Eigen::Matrix3d::Identity(), c), std::invalid_argument);
}

// ---- real data: the Malaga CARMEN log -------------------------------------------------------------
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct Scan {
  std::vector<Eigen::Vector2d> points;
  Eigen::Matrix3d T_world_laser;
};

std::vector<Scan> load_malaga() {
  std::ifstream in(std::string(HOLOSCENE_TEST_DATA) + "/malaga_localization_demo.carmen.log");
  std::vector<Scan> scans;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("FLASER", 0) != 0) continue;
    std::istringstream s(line);
    std::string tag;
    int n;
    s >> tag >> n;
    std::vector<double> r(n);
    for (double& v : r) s >> v;
    double x, y, th;
    s >> x >> y >> th;
    Scan scan;
    for (int i = 0; i < n; ++i) {
      const double a = -M_PI / 2 + M_PI * i / (n - 1);
      if (r[i] > 0.05 && r[i] < 80.0) scan.points.emplace_back(r[i] * std::cos(a), r[i] * std::sin(a));
    }
    scan.T_world_laser = se2(x, y, th);
    scans.push_back(std::move(scan));
  }
  return scans;
}

}  // namespace

TEST(ICP2DRealLog, ScanToScanOnMalagaStaysNearOdometryAndMethodsAgree) {
  const auto scans = load_malaga();
  ASSERT_FALSE(scans.empty()) << "tests/data/malaga_localization_demo.carmen.log missing";
  ASSERT_EQ(scans.size(), 37u);
  for (std::size_t i = 1; i < scans.size(); ++i) {
    const Eigen::Matrix3d T_odom = scans[i - 1].T_world_laser.inverse() * scans[i].T_world_laser;
    ICP2DConfig c;
    c.method = ICPMethod::PointToLine;
    const auto a = icp2d(scans[i].points, scans[i - 1].points, T_odom, c);
    c.method = ICPMethod::PointToPoint;
    const auto b = icp2d(scans[i].points, scans[i - 1].points, T_odom, c);
    ASSERT_TRUE(a.converged) << i << " " << a.status;
    ASSERT_TRUE(b.converged) << i << " " << b.status;
    const Eigen::Matrix3d D = T_odom.inverse() * a.T_target_source;
    EXPECT_LT((D.topRightCorner<2, 1>().norm()), 0.35) << i;
    EXPECT_LT(std::abs(angle_of(D)), 4.0 * M_PI / 180) << i;
    const Eigen::Matrix3d E = a.T_target_source.inverse() * b.T_target_source;
    EXPECT_LT((E.topRightCorner<2, 1>().norm()), 0.06) << i;
    EXPECT_LT(std::abs(angle_of(E)), 1.0 * M_PI / 180) << i;
    EXPECT_GT(a.inlier_ratio, 0.6) << i;
  }
}
