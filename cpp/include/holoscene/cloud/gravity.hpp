#pragma once
// Gravity (the world's up direction) from one depth image: the dominant horizontal planes (floor, table
// tops) found by PCL's SAC plane segmentation. Used when a sequence has no ground-truth poses.
#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace holoscene::cloud {

/// Settings of estimate_gravity.
struct GravityConfig {
  int max_points = 6000;           ///< the depth image is strided to about this many points
  double min_depth = 0.2;
  double max_depth = 3.0;          ///< far depth is coarsely quantized: its steps fake slanted planes
  double distance_threshold = 0.03;  ///< RANSAC inlier distance to a plane (m)
  double max_tilt_deg = 45.0;      ///< planes whose normal is further than this from the prior up are walls
  int max_planes = 4;              ///< horizontal planes extracted (largest first)
  double min_inlier_fraction = 0.05;  ///< a plane smaller than this fraction of the points is ignored
  int iterations = 500;            ///< RANSAC iterations per plane
  int seed = 0;                    ///< RANSAC seed (same seed, same answer)
};

/// Result of estimate_gravity, in the camera frame (OpenCV axes).
struct GravityEstimate {
  bool valid = false;               ///< false: no horizontal plane was found
  Eigen::Vector3d up_cam = Eigen::Vector3d(0, -1, 0);  ///< unit up vector (against gravity)
  double floor_height = 0.0;        ///< camera height above the lowest horizontal plane (m)
  double inlier_fraction = 0.0;     ///< fraction of the points on the horizontal planes used
  int planes = 0;                   ///< horizontal planes found
};

/// Estimates the up direction from the horizontal planes seen in `depth` (CV_32F metres, NaN/0 = none);
/// `prior_up_cam` (unit) is the expected up direction (a camera held upright: (0, -1, 0)).
GravityEstimate estimate_gravity(const cv::Mat& depth, const Eigen::Matrix3d& K, const Eigen::Vector3d& prior_up_cam,
                                 const GravityConfig& config);

}  // namespace holoscene::cloud
