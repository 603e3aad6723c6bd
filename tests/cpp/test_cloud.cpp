// cloud module: boxes and gravity on analytically ray-cast depth images (floor + one box) with known truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "holoscene/cloud/gravity.hpp"
#include "holoscene/cloud/object_box.hpp"

using namespace holoscene::cloud;

namespace {

struct Scene {
  Eigen::Vector3d lo{2.0, -0.2, 0.0}, hi{2.4, 0.2, 0.5};  // the box, on the floor z = 0
};

Eigen::Matrix3d K() {
  Eigen::Matrix3d k;
  k << 525, 0, 319.5, 0, 525, 239.5, 0, 0, 1;
  return k;
}

// Camera at height 1 m looking along world +x, pitched down by `pitch_deg`.
Eigen::Matrix4d camera(double pitch_deg) {
  Eigen::Matrix3d R0;  // columns: camera x, y, z in the world
  R0.col(0) = Eigen::Vector3d(0, -1, 0);
  R0.col(1) = Eigen::Vector3d(0, 0, -1);
  R0.col(2) = Eigen::Vector3d(1, 0, 0);
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(pitch_deg * M_PI / 180, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = pitch * R0;
  T(2, 3) = 1.0;
  return T;
}

cv::Mat render(const Scene& s, const Eigen::Matrix4d& T, cv::Mat* rgb) {
  cv::Mat d(480, 640, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  *rgb = cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>(), Ki = K().inverse();
  const Eigen::Vector3d o = T.topRightCorner<3, 1>();
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3d rc = Ki * Eigen::Vector3d(u, v, 1), r = R * rc;
      double t_best = std::numeric_limits<double>::infinity();
      bool box = false;
      if (r.z() < -1e-9) t_best = -o.z() / r.z();  // floor
      double t0 = 0, t1 = 1e9;
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        if (std::abs(r[a]) < 1e-12) { hit = o[a] >= s.lo[a] && o[a] <= s.hi[a]; continue; }
        double ta = (s.lo[a] - o[a]) / r[a], tb = (s.hi[a] - o[a]) / r[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta), t1 = std::min(t1, tb);
        hit = t0 <= t1;
      }
      if (hit && t0 < t_best) t_best = t0, box = true;
      if (std::isfinite(t_best) && t_best * rc.z() < 8) {
        d.at<float>(v, u) = static_cast<float>(t_best * rc.z());
        if (box) rgb->at<cv::Vec3b>(v, u) = cv::Vec3b(200, 30, 30);
      }
    }
  return d;
}

}  // namespace

TEST(ObjectBoxes, BoxOnTheFloorIsRecovered) {
  Scene s;
  const Eigen::Matrix4d T = camera(15);
  cv::Mat rgb;
  const cv::Mat d = render(s, T, &rgb);
  // The 2D box: bounds of the box's projected corners, padded by 5 px (background and floor inside it).
  const Eigen::Matrix4d Tcw = T.inverse();
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p(c & 1 ? s.hi.x() : s.lo.x(), c & 2 ? s.hi.y() : s.lo.y(), c & 4 ? s.hi.z() : s.lo.z());
    const Eigen::Vector3d q = K() * (Tcw.topLeftCorner<3, 3>() * p + Tcw.topRightCorner<3, 1>());
    u0 = std::min(u0, q.x() / q.z()), u1 = std::max(u1, q.x() / q.z());
    v0 = std::min(v0, q.y() / q.z()), v1 = std::max(v1, q.y() / q.z());
  }
  const std::vector<Eigen::Vector4d> boxes{Eigen::Vector4d(u0 - 5, v0 - 5, u1 + 5, v1 + 5)};
  const auto out = fit_object_boxes(d, rgb, K(), T, boxes, ObjectBoxConfig{});
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(out[0].valid);
  EXPECT_NEAR(out[0].center.x(), 2.2, 0.05);
  EXPECT_NEAR(out[0].center.y(), 0.0, 0.03);
  EXPECT_NEAR(out[0].center.z(), 0.25, 0.03);
  EXPECT_NEAR(out[0].size.z(), 0.5, 0.04);
  EXPECT_NEAR(std::max(out[0].size.x(), out[0].size.y()), 0.4, 0.05);
  EXPECT_GT(out[0].mean_rgb.x(), 150);  // the red box, not the grey floor
  EXPECT_LT(out[0].mean_rgb.y(), 60);
}

TEST(ObjectBoxes, EmptyDepthGivesInvalidBox) {
  const cv::Mat d(480, 640, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const auto out = fit_object_boxes(d, cv::Mat(), K(), Eigen::Matrix4d::Identity(),
                                    {Eigen::Vector4d(10, 10, 100, 100)}, ObjectBoxConfig{});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].valid);
}

TEST(ObjectBoxes, BadInputThrows) {
  const cv::Mat d(10, 10, CV_32F, cv::Scalar(1.0f));
  EXPECT_THROW(fit_object_boxes(d, cv::Mat(), K(), Eigen::Matrix4d::Identity(), {Eigen::Vector4d(5, 5, 1, 1)},
                                ObjectBoxConfig{}),
               std::invalid_argument);
  EXPECT_THROW(fit_object_boxes(cv::Mat(10, 10, CV_8U), cv::Mat(), K(), Eigen::Matrix4d::Identity(), {},
                                ObjectBoxConfig{}),
               std::invalid_argument);
}

TEST(Gravity, PitchedCameraUpDirection) {
  for (double pitch : {0.0, 20.0, 35.0}) {
    const Eigen::Matrix4d T = camera(pitch);
    cv::Mat rgb;
    const cv::Mat d = render(Scene{}, T, &rgb);
    const GravityEstimate g = estimate_gravity(d, K(), Eigen::Vector3d(0, -1, 0), GravityConfig{});
    ASSERT_TRUE(g.valid) << pitch;
    const Eigen::Vector3d truth = T.topLeftCorner<3, 3>().transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_GT(g.up_cam.dot(truth), std::cos(1.0 * M_PI / 180)) << pitch;
    EXPECT_NEAR(g.floor_height, 1.0, 0.02) << pitch;
  }
}
