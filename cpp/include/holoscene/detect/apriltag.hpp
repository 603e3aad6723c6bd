#pragma once
/// @file apriltag.hpp
/// AprilTag fiducials (libapriltag): tag bitmaps of the real families and a detector wrapper.
/// libapriltag types stay inside apriltag.cpp; this header uses Eigen, cv::Mat and the STL only.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace holoscene::detect {

/// Names of the tag families libapriltag provides ("tag36h11", "tag25h9", "tag16h5", "tagStandard41h12", ...).
std::vector<std::string> apriltag_families();

/// Number of codes (valid ids) of a family; throws std::invalid_argument for an unknown family.
int apriltag_family_size(const std::string& family);

/// The tag bitmap of `tag_id` in `family`, one pixel per bit cell, including the white outer border
/// (for tag36h11: 10x10 pixels, 0 = black, 255 = white), exactly as libapriltag's apriltag_to_image
/// renders it. Row 0 is the top of the tag as printed. Throws std::invalid_argument for an unknown family
/// or an id outside [0, apriltag_family_size(family)).
cv::Mat apriltag_bitmap(const std::string& family, int tag_id);

/// (first, last + 1) bitmap cell of the quad the detector finds in `family` (libapriltag's width_at_border
/// cells, centred): its corners are the detection's corners and its side is the `tag_size` of the pose
/// (tag36h11: the black square, cells 1..8 of 10; tagStandard41h12: cells 2..6 of 9). Throws
/// std::invalid_argument for an unknown family.
std::pair<int, int> apriltag_quad_cells(const std::string& family);

/// One detected tag.
struct AprilTagDetection {
  std::string family;        ///< family name, e.g. "tag36h11"
  int id = -1;               ///< decoded tag id
  int hamming = 0;           ///< number of corrected bit errors
  float decision_margin = 0; ///< mean |intensity - threshold| over the data bits (higher is better)
  Eigen::Vector2d center;    ///< tag centre in pixels (x right, y down; pixel centres at integers, as OpenCV)
  /// Corners in pixels, row k = (x, y) of corner k. Order as libapriltag reports it: the images of the ideal
  /// tag corners (-1, 1), (1, 1), (1, -1), (-1, -1); for an upright tag that is bottom-left, bottom-right,
  /// top-right, top-left (counter-clockwise as seen in the image).
  Eigen::Matrix<double, 4, 2, Eigen::RowMajor> corners;
  Eigen::Matrix3d homography;  ///< maps ideal tag coordinates [-1, 1]^2 (homogeneous) to pixels
  /// True when detect() was given a tag size and intrinsics and the pose below is filled.
  bool has_pose = false;
  /// Tag pose in the camera frame (OpenCV camera: x right, y down, z forward). Tag frame: origin at the tag
  /// centre, x to the tag's right, y down the tag, z into the tag (away from a viewer in front of it).
  Eigen::Matrix4d T_cam_tag = Eigen::Matrix4d::Identity();
  double pose_error = 0.0;  ///< object-space error of libapriltag's estimate_tag_pose
};

/// Pinhole intrinsics and physical tag size for tag pose estimation.
struct AprilTagPoseParams {
  double tag_size = 0.0;  ///< side of the black square in metres (tag36h11: 8/10 of the printed bitmap side)
  double fx = 0.0;        ///< focal length x (pixels)
  double fy = 0.0;        ///< focal length y (pixels)
  double cx = 0.0;        ///< principal point x (pixels)
  double cy = 0.0;        ///< principal point y (pixels)
};

/// Detector parameters (the fields of libapriltag's apriltag_detector_t).
struct AprilTagDetectorConfig {
  std::string family = "tag36h11";  ///< tag family to detect
  int max_hamming = 1;              ///< bit errors the decoder may correct (0..2; more means more false positives)
  int nthreads = 1;                 ///< libapriltag worker threads
  float quad_decimate = 1.0f;       ///< quad detection on an image decimated by this factor (>= 1)
  float quad_sigma = 0.0f;          ///< Gaussian blur (pixels) before segmentation (>= 0)
  bool refine_edges = true;         ///< snap quad edges to strong gradients
  double decode_sharpening = 0.25;  ///< sharpening of the decoded payload (>= 0)
};

/// Wraps apriltag_detector_create / apriltag_detector_detect. detect() is serialised internally with a mutex
/// (libapriltag detectors are not re-entrant), so one instance may be shared between threads.
class AprilTagDetector {
 public:
  /// Throws std::invalid_argument on an unknown family or out-of-range parameters.
  explicit AprilTagDetector(const AprilTagDetectorConfig& config = {});
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  /// Detects tags in an 8-bit single-channel image (CV_8UC1, non-empty). Throws std::invalid_argument otherwise.
  std::vector<AprilTagDetection> detect(const cv::Mat& grey) const;

  /// As detect(), and estimates each tag's pose with libapriltag's estimate_tag_pose (homography + orthogonal
  /// iteration). Throws std::invalid_argument unless tag_size, fx, fy > 0 and all parameters are finite.
  std::vector<AprilTagDetection> detect(const cv::Mat& grey, const AprilTagPoseParams& pose) const;

  /// The configuration this detector was built with.
  const AprilTagDetectorConfig& config() const;

 private:
  std::vector<AprilTagDetection> detect_impl(const cv::Mat& grey, const AprilTagPoseParams* pose) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace holoscene::detect
