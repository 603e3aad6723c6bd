// rgbd module: odometry recovers a known camera motion in an analytically ray-cast room (floor, walls, a box).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "holoscene/rgbd/odometry.hpp"

using namespace holoscene::rgbd;

namespace {

Eigen::Matrix3d K() {
  Eigen::Matrix3d k;
  k << 525, 0, 319.5, 0, 525, 239.5, 0, 0, 1;
  return k;
}

// Camera at (x, y, 1.2) looking along +x turned by `yaw`, pitched down 10 deg.
Eigen::Matrix4d camera(double x, double y, double yaw) {
  Eigen::Matrix3d R0;
  R0.col(0) = Eigen::Vector3d(0, -1, 0);
  R0.col(1) = Eigen::Vector3d(0, 0, -1);
  R0.col(2) = Eigen::Vector3d(1, 0, 0);
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = turn * pitch * R0;
  T.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, 1.2);
  return T;
}

// Room [-1, 4] x [-2, 2] x [0, 2.6] with two boxes; grey levels vary with position (texture for photometry).
void render(const Eigen::Matrix4d& T, cv::Mat* grey, cv::Mat* depth) {
  *depth = cv::Mat(480, 640, CV_32F, cv::Scalar(0));
  *grey = cv::Mat(480, 640, CV_8U, cv::Scalar(0));
  const Eigen::Vector3d lo[2] = {{2.0, -0.8, 0.0}, {2.8, 0.5, 0.0}}, hi[2] = {{2.5, -0.2, 0.7}, {3.3, 1.1, 1.2}};
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>(), Ki = K().inverse();
  const Eigen::Vector3d o = T.topRightCorner<3, 1>();
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d rc = Ki * Eigen::Vector3d(u, v, 1), r = R * rc;
      double t = std::numeric_limits<double>::infinity();
      const double planes[6][2] = {{2, 0.0}, {2, 2.6}, {0, -1.0}, {0, 4.0}, {1, -2.0}, {1, 2.0}};
      for (const auto& p : planes) {
        const int a = static_cast<int>(p[0]);
        if (std::abs(r[a]) > 1e-12) {
          const double ta = (p[1] - o[a]) / r[a];
          if (ta > 1e-6) t = std::min(t, ta);
        }
      }
      for (int b = 0; b < 2; ++b) {
        double t0 = 0, t1 = 1e9;
        bool hit = true;
        for (int a = 0; a < 3 && hit; ++a) {
          if (std::abs(r[a]) < 1e-12) { hit = o[a] >= lo[b][a] && o[a] <= hi[b][a]; continue; }
          double ta = (lo[b][a] - o[a]) / r[a], tb = (hi[b][a] - o[a]) / r[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta), t1 = std::min(t1, tb);
          hit = t0 <= t1;
        }
        if (hit && t0 > 0) t = std::min(t, t0);
      }
      const Eigen::Vector3d p = o + t * r;
      depth->at<float>(v, u) = static_cast<float>(t * rc.z());
      grey->at<uint8_t>(v, u) = static_cast<uint8_t>(128 + 60 * std::sin(7 * p.x()) * std::cos(5 * p.y() + 3 * p.z()));
    }
}

}  // namespace

TEST(RgbdOdometry, RecoversKnownMotion) {
  if (!odometry_available()) GTEST_SKIP() << "built without OpenCV's rgbd module";
  for (const std::string method : {"icp", "rgbd_icp"}) {
    RgbdOdometryConfig cfg;
    cfg.method = method;
    RgbdOdometry odo(K(), cfg);
    const Eigen::Matrix4d T0 = camera(0, 0, 0);
    Eigen::Matrix4d last;
    for (int i = 0; i < 6; ++i) {
      const Eigen::Matrix4d T = camera(0.04 * i, 0.01 * i, 0.02 * i);
      cv::Mat g, d;
      render(T, &g, &d);
      bool ok = false;
      last = odo.track(g, d, &ok);
      EXPECT_TRUE(ok) << method << " frame " << i;
      const Eigen::Matrix4d truth = T0.inverse() * T;
      EXPECT_LT((last.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm(), 0.01) << method << " frame " << i;
      const Eigen::AngleAxisd err(Eigen::Matrix3d(last.topLeftCorner<3, 3>().transpose() * truth.topLeftCorner<3, 3>()));
      EXPECT_LT(std::abs(err.angle()), 0.5 * M_PI / 180) << method << " frame " << i;
    }
    EXPECT_EQ(odo.frames(), 6);
  }
}

TEST(RgbdOdometry, BadInputThrows) {
  if (!odometry_available()) GTEST_SKIP();
  RgbdOdometryConfig cfg;
  cfg.method = "nope";
  EXPECT_THROW(RgbdOdometry(K(), cfg), std::invalid_argument);
  RgbdOdometry odo(K(), RgbdOdometryConfig{});
  EXPECT_THROW(odo.track(cv::Mat(10, 10, CV_8U), cv::Mat(5, 5, CV_32F)), std::invalid_argument);
}
