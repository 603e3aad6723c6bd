#pragma once
// 3D boxes of detected objects from registered RGB-D frames (system B: "3D boxes from depth").
// PCL does the point-cloud work behind cpp/src/cloud; this header uses Eigen and cv::Mat only.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

namespace holoscene::cloud {

/// Settings of fit_object_boxes (all lengths in metres).
struct ObjectBoxConfig {
  int max_points = 2000;             ///< pixels inside a 2D box are strided so at most this many are back-projected
  double min_depth = 0.1;            ///< valid depth range
  double max_depth = 10.0;
  int outlier_neighbours = 12;       ///< statistical outlier removal: k neighbours ...
  double outlier_stddev = 8.0;       ///< ... and the std-dev multiplier (loose: a grazing surface is sparse, not noise)
  double cluster_tolerance = 0.05;   ///< Euclidean clustering: neighbours closer than max(this, ...
  double cluster_spacing = 8.0;      ///< ... this x the sampled pixel spacing, stride x depth / fx) join one cluster
  int min_cluster_points = 8;        ///< smaller clusters are noise
  double plane_band = 0.015;         ///< half thickness of the supporting horizontal plane that is removed
  double min_plane_fraction = 0.15;  ///< a z-histogram peak holding this fraction of the points is a plane
  double floor_fraction = 0.05;      ///< the frame's lowest z band holding this share of its depth is the floor (0: off)
  double centre_fraction = 0.4;      ///< side of the central window of the 2D box, relative to the box
  bool one_owner = true;             ///< a box whose cluster is mostly a smaller detection's is fitted without it
  int refit_bridge = 4;              ///< in that refit, neighbours link across up to this many cells other boxes hold
  int max_walls = 2;                 ///< room walls removed per box (0: off); a wall is a vertical plane that ...
  double wall_min_fraction = 0.1;    ///< ... holds this share of the box's points, ...
  double wall_band = 0.02;           ///< ... within max(this, wall_band_quadratic x z^2) of it (the depth noise), ...
  double wall_band_quadratic = 0.006;
  double wall_outside = 0.5;         ///< ... goes on outside the 2D box (this share of a margin band's pixels on it) ...
  double wall_front = 0.8;           ///< ... and has at least this share of the other points on the camera's side
};

/// A gravity-aligned box fitted to one 2D detection (world frame, z up).
struct ObjectBox {
  bool valid = false;           ///< false: no usable depth inside the 2D box
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< extents along the box's x, y (footprint rectangle) and z
  double yaw = 0.0;             ///< rotation of the footprint rectangle about world z
  Eigen::Vector3d mean_rgb = Eigen::Vector3d::Zero();  ///< mean colour of the kept points, 0..255
  int points = 0;               ///< points in the kept cluster
};

/// Fits one box per 2D box [x0, y0, x1, y1] (pixels, x1/y1 exclusive): back-projects the depth inside it,
/// removes a supporting horizontal plane (the densest z band below the box centre's height) with what is below,
/// removes room walls (a vertical plane that continues outside the 2D box, with the object in front of it: its
/// points and what lies behind it), removes outliers (PCL statistical
/// outlier removal), clusters the rest (Euclidean distance between neighbours on the pixel grid), keeps the
/// cluster that best covers the box centre and fits an upright box
/// (yaw from the minimum-area rectangle of the cluster's footprint). One pixel, one object: a box whose cluster
/// lies mostly on pixels the cut-out of a smaller detection took (the chair in front of a desk) is fitted again
/// without those pixels (`one_owner`). `depth` is CV_32F metres (NaN/0 = none),
/// `rgb` CV_8UC3 of the same size (or empty: no colour), `K` the pinhole matrix, `T_world_cam` the camera
/// pose in a world frame whose z is up. Boxes are fitted in parallel; throws std::invalid_argument on bad input.
std::vector<ObjectBox> fit_object_boxes(const cv::Mat& depth, const cv::Mat& rgb, const Eigen::Matrix3d& K,
                                        const Eigen::Matrix4d& T_world_cam,
                                        const std::vector<Eigen::Vector4d>& boxes, const ObjectBoxConfig& config);

}  // namespace holoscene::cloud
