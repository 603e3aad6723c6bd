// RGB-D odometry on OpenCV's contrib rgbd module (compiled in only when CMake found opencv_rgbd).
#include "holoscene/rgbd/odometry.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>

#ifdef HOLOSCENE_WITH_OPENCV_RGBD
#include <opencv2/rgbd.hpp>
#endif

namespace holoscene::rgbd {

bool odometry_available() {
#ifdef HOLOSCENE_WITH_OPENCV_RGBD
  return true;
#else
  return false;
#endif
}

struct RgbdOdometry::Impl {
  RgbdOdometryConfig cfg;
#ifdef HOLOSCENE_WITH_OPENCV_RGBD
  cv::Ptr<cv::rgbd::Odometry> odo;
#endif
  cv::Mat kf_grey, kf_depth, prev_grey, prev_depth;
  Eigen::Matrix4d T_kf = Eigen::Matrix4d::Identity(), T_prev = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d velocity = Eigen::Matrix4d::Identity();  // T_prevprev_prev
  int n = 0, n_kf = 0;
};

namespace {

cv::Mat clean_depth(const cv::Mat& depth, double lo, double hi) {
  cv::Mat d = depth.clone();
  for (int v = 0; v < d.rows; ++v) {
    float* r = d.ptr<float>(v);
    for (int u = 0; u < d.cols; ++u)
      if (!(r[u] >= lo && r[u] <= hi)) r[u] = std::numeric_limits<float>::quiet_NaN();
  }
  return d;
}

Eigen::Matrix4d from_cv(const cv::Mat& M) {
  Eigen::Matrix4d T;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) T(i, j) = M.at<double>(i, j);
  return T;
}

cv::Mat to_cv(const Eigen::Matrix4d& T) {
  cv::Mat M(4, 4, CV_64F);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) M.at<double>(i, j) = T(i, j);
  return M;
}

}  // namespace

RgbdOdometry::RgbdOdometry(const Eigen::Matrix3d& K, const RgbdOdometryConfig& config) : impl_(new Impl) {
  if (!K.allFinite() || !(K(0, 0) > 0) || !(K(1, 1) > 0))
    throw std::invalid_argument("K must be a finite pinhole matrix with fx, fy > 0");
  if (!(config.min_depth > 0) || !(config.max_depth > config.min_depth) || !(config.max_depth_diff > 0) ||
      !(config.max_points_part > 0 && config.max_points_part <= 1))
    throw std::invalid_argument("RgbdOdometryConfig: need 0 < min_depth < max_depth, max_depth_diff > 0, "
                                "0 < max_points_part <= 1");
  impl_->cfg = config;
#ifdef HOLOSCENE_WITH_OPENCV_RGBD
  cv::Mat Kc(3, 3, CV_32F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Kc.at<float>(i, j) = static_cast<float>(K(i, j));
  const float lo = static_cast<float>(config.min_depth), hi = static_cast<float>(config.max_depth);
  const float dd = static_cast<float>(config.max_depth_diff), part = static_cast<float>(config.max_points_part);
  // The default motion gates (max translation/rotation per call) reject keyframe gaps; the keyframe policy
  // bounds the motion instead.
  auto loosen = [](auto p) {
    p->setMaxTranslation(1.0);
    p->setMaxRotation(60.0);
    return p;
  };
  if (config.method == "rgbd")
    impl_->odo = loosen(cv::rgbd::RgbdOdometry::create(Kc, lo, hi, dd, std::vector<int>(), std::vector<float>(), part));
  else if (config.method == "icp")
    impl_->odo = loosen(cv::rgbd::ICPOdometry::create(Kc, lo, hi, dd, part));
  else if (config.method == "rgbd_icp")
    impl_->odo = loosen(cv::rgbd::RgbdICPOdometry::create(Kc, lo, hi, dd, part));
  else
    throw std::invalid_argument("method must be 'rgbd', 'icp' or 'rgbd_icp', got '" + config.method + "'");
#else
  throw std::runtime_error("RGB-D odometry needs OpenCV's rgbd module (Debian libopencv-contrib-dev); "
                           "this holoscene was built without it");
#endif
}

RgbdOdometry::~RgbdOdometry() = default;

int RgbdOdometry::frames() const { return impl_->n; }
int RgbdOdometry::keyframes() const { return impl_->n_kf; }

Eigen::Matrix4d RgbdOdometry::track(const cv::Mat& grey, const cv::Mat& depth, bool* ok, bool* keyframe) {
  if (grey.empty() || grey.type() != CV_8UC1) throw std::invalid_argument("grey must be a non-empty (H, W) uint8 image");
  if (depth.type() != CV_32FC1 || depth.size() != grey.size())
    throw std::invalid_argument("depth must be a float32 (H, W) image of the grey image's size");
  Impl& s = *impl_;
  const cv::Mat d = clean_depth(depth, s.cfg.min_depth, s.cfg.max_depth);
  bool aligned = true, new_kf = false;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  if (s.n == 0) {
    new_kf = true;
  } else {
#ifdef HOLOSCENE_WITH_OPENCV_RGBD
    const Eigen::Matrix4d guess = s.T_prev * s.velocity;  // T_first_cam predicted
    cv::Mat Rt;
    // OpenCV's Rt maps points of the source camera into the destination camera: T_dst_src.
    aligned = s.odo->compute(s.kf_grey, s.kf_depth, cv::Mat(), grey, d, cv::Mat(), Rt, to_cv(guess.inverse() * s.T_kf));
    if (aligned) {
      T = s.T_kf * from_cv(Rt).inverse();
    } else {
      aligned = s.odo->compute(s.prev_grey, s.prev_depth, cv::Mat(), grey, d, cv::Mat(), Rt, to_cv(guess.inverse() * s.T_prev));
      T = aligned ? Eigen::Matrix4d(s.T_prev * from_cv(Rt).inverse()) : guess;
      new_kf = true;  // the keyframe was lost
    }
#endif
    const Eigen::Matrix4d rel = s.T_kf.inverse() * T;
    const double angle = Eigen::AngleAxisd(Eigen::Matrix3d(rel.topLeftCorner<3, 3>())).angle() * 180.0 / M_PI;
    if (rel.topRightCorner<3, 1>().norm() > s.cfg.keyframe_translation || angle > s.cfg.keyframe_rotation_deg)
      new_kf = true;
    s.velocity = s.T_prev.inverse() * T;
  }
  if (new_kf) {
    s.kf_grey = grey.clone(), s.kf_depth = d.clone(), s.T_kf = T;
    ++s.n_kf;
  }
  s.prev_grey = grey.clone(), s.prev_depth = d, s.T_prev = T;
  ++s.n;
  if (ok) *ok = aligned;
  if (keyframe) *keyframe = new_kf;
  return T;
}

}  // namespace holoscene::rgbd
