// Issue 13 regressions in the C++ core: entry checks that used to let bad input through to a crash,
// std::bad_alloc or a made-up result.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

#include "holoscene/core/memory.hpp"
#include "holoscene/core/threads.hpp"
#include "holoscene/detect/hog.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/grid/octomap3d.hpp"
#include "holoscene/sim/raycast.hpp"
#include "holoscene/stereo/sgm.hpp"

namespace {

template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

struct RestoreLimit {
  std::uint64_t before = holoscene::memory_limit();
  ~RestoreLimit() { holoscene::set_memory_limit(before); }
};

}  // namespace

TEST(Hardening, ThreadCountOutOfRangeThrows) {
  const int before = holoscene::get_num_threads();
  EXPECT_THROW(holoscene::set_num_threads(70000), std::invalid_argument);
  EXPECT_THROW(holoscene::set_num_threads(-5), std::invalid_argument);
  EXPECT_EQ(holoscene::get_num_threads(), before);  // a rejected count changes nothing
  holoscene::set_num_threads(holoscene::kMaxThreads);
  EXPECT_EQ(holoscene::get_num_threads(), holoscene::kMaxThreads);
  holoscene::set_num_threads(before);
}

TEST(Hardening, ParseBytes) {
  EXPECT_EQ(holoscene::parse_bytes("4096", "x"), 4096u);
  EXPECT_EQ(holoscene::parse_bytes("16G", "x"), std::uint64_t(16) << 30);
  EXPECT_EQ(holoscene::parse_bytes("1.5KiB", "x"), 1536u);
  for (const char* bad : {"", "G", "-1", "12Q", "nan", "1e30", "5 M"})
    EXPECT_THROW(holoscene::parse_bytes(bad, "x"), std::invalid_argument) << bad;
}

TEST(Hardening, GridOverBudgetThrowsBeforeAllocating) {
  const std::string msg = message_of([] { holoscene::grid::OccupancyGrid(1.0, 44000, 44000, {0, 0}); });
  EXPECT_NE(msg.find("44000 x 44000 cells"), std::string::npos) << msg;
  EXPECT_NE(msg.find("11616000000 bytes"), std::string::npos) << msg;
  RestoreLimit restore;
  holoscene::set_memory_limit(1 << 20);
  EXPECT_THROW(holoscene::grid::OccupancyGrid(0.1, 100, 100, {0, 0}), std::invalid_argument);
  holoscene::set_memory_limit(64 << 20);
  EXPECT_NO_THROW(holoscene::grid::OccupancyGrid(0.1, 100, 100, {0, 0}));
}

TEST(Hardening, OctoMapInsertOverBudgetThrowsBeforeInserting) {
  // 20,000 rays up to 3 km long at 0.1 m voxels: std::bad_alloc (an abort) in OctoMap's key sets before
  std::mt19937 rng(0);
  std::uniform_real_distribution<double> u(-3000, 3000);
  std::vector<double> xyz(3 * 20000);
  for (double& v : xyz) v = u(rng);
  holoscene::grid::OctoMap3D m(0.1);
  const std::string msg = message_of([&] { m.insert_cloud(xyz.data(), 20000, Eigen::Vector3d::Zero(), -1); });
  EXPECT_NE(msg.find("OctoMap3D.insert_cloud of 20000 points"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bytes"), std::string::npos) << msg;
  EXPECT_EQ(m.size(), 0u);
  EXPECT_THROW(m.insert_cloud_octomap(xyz.data(), 20000, Eigen::Vector3d::Zero(), -1), std::invalid_argument);
  EXPECT_NO_THROW(m.insert_cloud(xyz.data(), 20000, Eigen::Vector3d::Zero(), 2.0));  // truncated at 2 m: small
  EXPECT_GT(m.size(), 0u);
}

TEST(Hardening, OctoMapRayLongerThanOctoMapsRayBufferThrows) {
  // OctoMap's KeyRay holds 100000 keys and only asserts: this ray (3 x 64000 key steps) overflowed the heap
  const Eigen::Vector3d a(-1600, -1600, -1600), b(1600, 1600, 1600);
  holoscene::grid::OctoMap3D m(0.05);
  EXPECT_NE(message_of([&] { m.insert_cloud(b.data(), 1, a, -1); }).find("crosses 192000 voxels"), std::string::npos);
  EXPECT_THROW(m.insert_cloud_octomap(b.data(), 1, a, -1), std::invalid_argument);
  EXPECT_THROW(m.insert_ray(a, b, -1), std::invalid_argument);
  EXPECT_EQ(m.size(), 0u);
  holoscene::grid::OctoMap3D coarse(0.1);  // 96000 steps: inside the buffer (ASan checks it)
  EXPECT_NO_THROW(coarse.insert_cloud(b.data(), 1, a, -1));
  EXPECT_NO_THROW(coarse.insert_cloud_octomap(b.data(), 1, a, -1));
  EXPECT_NO_THROW(coarse.insert_ray(a, b, -1));
  EXPECT_GT(coarse.num_leaves(), 0u);
}

TEST(Hardening, PoseFarOutsideTheGridIsRejected) {
  holoscene::grid::OccupancyGrid g(0.1, 10, 10, {0, 0});
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = 1.8e307;  // (t - origin) / resolution overflowed to infinity and marked two border cells
  const double r = 1.0, a = 0.0;
  const std::string msg = message_of([&] { g.insert_scan(&r, &a, 1, T, 10.0); });
  EXPECT_NE(msg.find("more than 1e15 cells"), std::string::npos) << msg;
  EXPECT_EQ(g.update_count(), 0u);
  T(0, 2) = 1.0;
  EXPECT_THROW(g.insert_scan(&r, &a, 1, T, 1e300), std::invalid_argument);  // max_range / resolution
}

TEST(Hardening, SgmCostVolumeOverBudgetThrows) {
  holoscene::stereo::SGMParams p;
  p.min_disparity = -32000;
  p.max_disparity = 128;
  const cv::Mat img(1024, 1024, CV_8U, cv::Scalar(0));
  const std::string msg = message_of([&] { holoscene::stereo::SGM(p).compute(img, img); });
  EXPECT_NE(msg.find("32128 disparities"), std::string::npos) << msg;
  EXPECT_NE(msg.find("memory limit"), std::string::npos) << msg;
}

TEST(Hardening, SgmMedianOneIsRejected) {
  holoscene::stereo::SGMParams p;
  p.median = 1;
  EXPECT_THROW(p.validate(0), std::invalid_argument);
}

// Found by fuzz/fuzz_raycast.py: a quad at x = 1e308 had infinite float bounds and build() crashed.
TEST(Hardening, RaycastPrimitiveFarAwayIsRejected) {
  holoscene::sim::Scene scene;
  scene.add_box(Eigen::Matrix4d::Identity(), Eigen::Vector3d(1, 1, 1), 0);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T(0, 3) = 1e308;
  EXPECT_THROW(scene.add_quad(T, 3.5, 4.9, 5), std::invalid_argument);
  EXPECT_THROW(scene.add_sphere(Eigen::Vector3d(0, 1e13, 0), 1.0, 0), std::invalid_argument);
  EXPECT_THROW(scene.add_plane(Eigen::Vector3d(0, 0, 1e13), Eigen::Vector3d(0, 0, 1), 0), std::invalid_argument);
  EXPECT_EQ(scene.size(), 1);
  scene.build();
}

// Found by fuzz/fuzz_hog.py: a box 1e15 px tall overflowed the int crop size (an OpenCV assertion).
TEST(Hardening, HogBoxFarOutsideTheImageIsRejected) {
  holoscene::detect::HOGPedestrianDetector det;
  const cv::Mat img(42, 6, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(det.score_windows(img, {Eigen::Vector4d(59, 43.7, 77.2, 1e15)}), std::invalid_argument);
  EXPECT_THROW(det.score_windows(img, {Eigen::Vector4d(-9e8, 0, -8.99e8, 1e6)}), std::invalid_argument);
  EXPECT_EQ(det.score_windows(img, {Eigen::Vector4d(-50, 0, 5, 40)}).size(), 1u);
}
