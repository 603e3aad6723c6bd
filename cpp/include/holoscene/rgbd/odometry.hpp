#pragma once
// RGB-D visual odometry for sequences without ground-truth poses: frame to keyframe alignment with OpenCV's
// contrib rgbd module (cv::rgbd::RgbdOdometry / ICPOdometry / RgbdICPOdometry), a constant-velocity initial
// guess and a new keyframe whenever the camera moved far enough from the last one.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <string>

namespace holoscene::rgbd {

/// Settings of RgbdOdometry (metres, degrees).
struct RgbdOdometryConfig {
  std::string method = "icp";         ///< "icp" (depth only), "rgbd" (photometric) or "rgbd_icp" (both)
  double min_depth = 0.3;
  double max_depth = 6.0;
  double max_depth_diff = 0.07;       ///< correspondence gate along z
  double max_points_part = 0.07;      ///< share of the pixels used
  double keyframe_translation = 0.25; ///< a new keyframe after this much motion from the last one ...
  double keyframe_rotation_deg = 15;  ///< ... or this much rotation
};

/// True when holoscene was built with OpenCV's rgbd module (Debian libopencv-contrib-dev).
bool odometry_available();

/// Tracks camera poses T_first_cam (the first frame is the identity).
class RgbdOdometry {
 public:
  /// Throws std::invalid_argument on a bad K or config, std::runtime_error when the rgbd module is missing.
  RgbdOdometry(const Eigen::Matrix3d& K, const RgbdOdometryConfig& config);
  ~RgbdOdometry();
  RgbdOdometry(const RgbdOdometry&) = delete;
  RgbdOdometry& operator=(const RgbdOdometry&) = delete;

  /// Adds a frame (`grey` CV_8UC1, `depth` CV_32FC1 metres, NaN/0 = none, same size) and returns its pose
  /// T_first_cam. `ok` is false when neither the keyframe nor the previous frame could be aligned (the pose
  /// is then the constant-velocity prediction).
  Eigen::Matrix4d track(const cv::Mat& grey, const cv::Mat& depth, bool* ok = nullptr, bool* keyframe = nullptr);

  int frames() const;
  int keyframes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace holoscene::rgbd
