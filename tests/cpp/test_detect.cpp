// AprilTag wrapper: a real family bitmap warped into an image is detected with its id and corners.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "holoscene/detect/apriltag.hpp"

using holoscene::detect::AprilTagDetector;
using holoscene::detect::AprilTagDetectorConfig;
using holoscene::detect::apriltag_bitmap;

namespace {

// Tag bitmap scaled by `s` (nearest), warped into a 480x640 mid-grey image by H (dst <- src).
cv::Mat render(int id, int s, const cv::Matx33d& H) {
  cv::Mat bmp = apriltag_bitmap("tag36h11", id), big;
  cv::resize(bmp, big, cv::Size(), s, s, cv::INTER_NEAREST);
  cv::Mat out(480, 640, CV_8UC1, cv::Scalar(128));
  cv::warpPerspective(big, out, cv::Mat(H), out.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
  return out;
}

cv::Point2d apply(const cv::Matx33d& H, double x, double y) {
  cv::Vec3d p = H * cv::Vec3d(x, y, 1.0);
  return {p[0] / p[2], p[1] / p[2]};
}

}  // namespace

TEST(AprilTagBitmap, Tag36h11HasWhiteBorderAndBlackSquare) {
  cv::Mat b = apriltag_bitmap("tag36h11", 7);
  ASSERT_EQ(b.rows, 10);
  ASSERT_EQ(b.cols, 10);
  ASSERT_EQ(b.type(), CV_8UC1);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(b.at<uint8_t>(0, i), 255);
    EXPECT_EQ(b.at<uint8_t>(9, i), 255);
    EXPECT_EQ(b.at<uint8_t>(i, 0), 255);
    EXPECT_EQ(b.at<uint8_t>(i, 9), 255);
  }
  for (int i = 1; i < 9; ++i) {
    EXPECT_EQ(b.at<uint8_t>(1, i), 0);
    EXPECT_EQ(b.at<uint8_t>(8, i), 0);
  }
  // Different ids have different payloads.
  EXPECT_GT(cv::norm(b, apriltag_bitmap("tag36h11", 8), cv::NORM_L1), 0.0);
}

TEST(AprilTagBitmap, RejectsBadArguments) {
  EXPECT_THROW(apriltag_bitmap("tag99h1", 0), std::invalid_argument);
  EXPECT_THROW(apriltag_bitmap("tag36h11", -1), std::invalid_argument);
  EXPECT_THROW(apriltag_bitmap("tag36h11", 587), std::invalid_argument);
  EXPECT_NO_THROW(apriltag_bitmap("tag36h11", 586));
}

TEST(AprilTagDetector, DetectsWarpedTagWithIdAndCorners) {
  const int s = 16;  // pixels per cell
  // A rotation + perspective warp of the tag image into the frame.
  cv::Matx33d H(0.9, -0.25, 250.0,
                0.2, 0.85, 120.0,
                0.0002, 0.0001, 1.0);
  cv::Mat img = render(42, s, H);
  AprilTagDetector det;
  auto dets = det.detect(img);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].id, 42);
  EXPECT_EQ(dets[0].hamming, 0);
  EXPECT_GT(dets[0].decision_margin, 20.0f);
  // Black square edges in source pixel coordinates (pixel centres at integers).
  const double lo = 1 * s - 0.5, hi = 9 * s - 0.5;
  // Ideal corners (-1,1),(1,1),(1,-1),(-1,-1) = bottom-left, bottom-right, top-right, top-left of the tag.
  const cv::Point2d expected[4] = {apply(H, lo, hi), apply(H, hi, hi), apply(H, hi, lo), apply(H, lo, lo)};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(dets[0].corners(k, 0), expected[k].x, 1.0) << "corner " << k;
    EXPECT_NEAR(dets[0].corners(k, 1), expected[k].y, 1.0) << "corner " << k;
  }
  cv::Point2d c = apply(H, 0.5 * (lo + hi), 0.5 * (lo + hi));
  EXPECT_NEAR(dets[0].center.x(), c.x, 1.0);
  EXPECT_NEAR(dets[0].center.y(), c.y, 1.0);
}

TEST(AprilTagDetector, PoseOfARenderedTagMatchesTheTruth) {
  using holoscene::detect::AprilTagPoseParams;
  // Tag frame: x right, y down, z into the tag; printed bitmap side 0.2 m -> black square 0.16 m.
  const double fx = 525, cx = 319.5, cy = 239.5, side = 0.2;
  const double a = 25.0 * M_PI / 180.0;
  Eigen::Matrix3d R = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX())).toRotationMatrix();
  Eigen::Vector3d t(0.12, -0.05, 1.1);
  const int s = 20, n = 10 * s;  // source image: 20 px per cell
  // Source pixel (u, v) -> tag plane (x, y): pixel edges at -0.5 and n - 0.5.
  Eigen::Matrix3d A;
  A << side / n, 0, (0.5 * side / n) - side / 2, 0, side / n, (0.5 * side / n) - side / 2, 0, 0, 1;
  Eigen::Matrix3d P;
  P.col(0) = R.col(0);
  P.col(1) = R.col(1);
  P.col(2) = t;
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fx, cy, 0, 0, 1;
  Eigen::Matrix3d He = K * P * A;
  cv::Matx33d H;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) H(i, j) = He(i, j);
  cv::Mat img = render(99, s, H);
  AprilTagDetector det;
  auto d = det.detect(img, AprilTagPoseParams{0.8 * side, fx, fx, cx, cy});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].id, 99);
  ASSERT_TRUE(d[0].has_pose);
  EXPECT_LT((d[0].T_cam_tag.block<3, 1>(0, 3) - t).norm(), 0.01);
  Eigen::Matrix3d dR = d[0].T_cam_tag.block<3, 3>(0, 0).transpose() * R;
  EXPECT_LT(std::acos(std::min(1.0, (dR.trace() - 1) / 2)) * 180 / M_PI, 2.0);
  // Without pose parameters no pose is reported; bad parameters throw.
  EXPECT_FALSE(det.detect(img)[0].has_pose);
  EXPECT_THROW(det.detect(img, AprilTagPoseParams{0.0, fx, fx, cx, cy}), std::invalid_argument);
  EXPECT_THROW(det.detect(img, AprilTagPoseParams{0.1, -1, fx, cx, cy}), std::invalid_argument);
}

TEST(AprilTagDetector, NothingInBlankImageAndRejectsBadInput) {
  AprilTagDetector det;
  cv::Mat blank(240, 320, CV_8UC1, cv::Scalar(200));
  EXPECT_TRUE(det.detect(blank).empty());
  EXPECT_THROW(det.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(det.detect(cv::Mat(100, 100, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(det.detect(cv::Mat(100, 100, CV_32F)), std::invalid_argument);
  AprilTagDetectorConfig bad;
  bad.family = "nope";
  EXPECT_THROW(AprilTagDetector{bad}, std::invalid_argument);
  bad = {};
  bad.max_hamming = 5;
  EXPECT_THROW(AprilTagDetector{bad}, std::invalid_argument);
}
