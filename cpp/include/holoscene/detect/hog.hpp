#pragma once
/// @file hog.hpp
/// Pedestrian detection with OpenCV's HOG people detector (cv::HOGDescriptor with the default 64x128
/// INRIA people SVM of objdetect): a full-image multi-scale search and the scoring of given candidate
/// boxes (the hypothesis mode fed by ground-plane / stixel hypotheses). Both return boxes tight around the
/// person, the raw SVM score and a calibrated score in [0, 1], after non-maximum suppression.
/// cv::HOGDescriptor stays inside hog.cpp; this header uses Eigen, cv::Mat and the STL only.

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <vector>

namespace holoscene::detect {

/// Geometry of the default people model: where the person sits inside the 64x128 detection window, as
/// fractions of the window's width and height, measured on rendered people (see hog.cpp and
/// benchmarks/RESULTS-detect.md). The tight box is centred horizontally in the window.
struct HOGWindowGeometry {
  double width_fraction;     ///< tight box width / window width
  double height_fraction;    ///< tight box height / window height
  double center_y_fraction;  ///< (tight box centre y - window top) / window height
};

/// The measured geometry of the default people model.
HOGWindowGeometry hog_window_geometry();

/// The box tight around the person of a detection window [x0, y0, x1, y1] (pixels).
Eigen::Vector4d hog_tight_box(const Eigen::Vector4d& window);

/// The detection window (aspect 1:2) whose tight box has the height and the centre of `box` (the inverse of
/// hog_tight_box for a box of the model's aspect ratio; the width of `box` is not used).
Eigen::Vector4d hog_window_for_box(const Eigen::Vector4d& box);

/// Intersection over union of two boxes [x0, y0, x1, y1] (0 when both are empty).
double box_iou(const Eigen::Vector4d& a, const Eigen::Vector4d& b);

/// Greedy non-maximum suppression: indices of the kept boxes, highest score first (ties: lower index first);
/// a box is dropped when its IoU with a kept box exceeds `iou_threshold`.
std::vector<int> non_maximum_suppression(const std::vector<Eigen::Vector4d>& boxes,
                                         const std::vector<double>& scores, double iou_threshold);

/// Parameters of HOGPedestrianDetector. validate() names the first field out of range.
struct HOGConfig {
  /// The image is upscaled by this factor before the pyramid, so that the smallest person found is
  /// height_fraction * 128 / upscale pixels tall (about 48 px at 2.0). > 0.
  double upscale = 2.0;
  /// Ratio between two pyramid levels (> 1).
  double scale_step = 1.05;
  /// Window stride in pyramid pixels: a positive multiple of 8 (the HOG block stride).
  int stride = 8;
  /// Windows may reach this many pyramid pixels beyond the image edges (OpenCV's padding; the image is
  /// mirrored there), so a person whose feet or head touch the border is still found: a multiple of 8, >= 0.
  int border = 16;
  /// Raw SVM score a window needs to be reported (detect, detect_windows).
  double hit_threshold = 0.5;
  /// NMS drops a box whose IoU (of tight boxes) with a higher-scoring one exceeds this. In (0, 1].
  double nms_iou = 0.4;
  /// Smallest and largest tight person height searched by detect(), in image pixels; max_height <= 0 means
  /// no upper limit. min_height > 0.
  double min_height = 50.0;
  double max_height = 0.0;
  /// Calibrated score = 1 / (1 + exp(-(calibration_slope * svm_score + calibration_offset))) (Platt scaling,
  /// fitted on rendered people and textured backgrounds). calibration_slope > 0.
  double calibration_slope = 3.45;
  double calibration_offset = 0.93;
  /// Throws std::invalid_argument naming the first field out of range.
  void validate() const;
};

/// One scored window.
struct HOGDetection {
  Eigen::Vector4d box;     ///< tight box around the person [x0, y0, x1, y1], image pixels
  Eigen::Vector4d window;  ///< the 64x128 detection window in image pixels (aspect 1:2)
  double svm_score = 0.0;  ///< linear SVM margin w . x + b (0 = the SVM's decision boundary)
  double score = 0.0;      ///< calibrated score in [0, 1]
};

/// HOG people detector (Dalal-Triggs features, OpenCV's default people SVM). Methods are const and safe to
/// call from several threads; the work is spread over holoscene's thread count (pyramid levels, windows),
/// and results do not depend on it.
class HOGPedestrianDetector {
 public:
  /// Throws std::invalid_argument if the config is out of range.
  explicit HOGPedestrianDetector(const HOGConfig& config = {});
  ~HOGPedestrianDetector();
  HOGPedestrianDetector(const HOGPedestrianDetector&) = delete;
  HOGPedestrianDetector& operator=(const HOGPedestrianDetector&) = delete;

  /// Full-image multi-scale search of an 8-bit image (CV_8UC1 or CV_8UC3, any channel order): windows with
  /// svm_score >= hit_threshold whose tight height is in [min_height, max_height], after NMS, best first.
  /// Throws std::invalid_argument for an empty image or another type.
  std::vector<HOGDetection> detect(const cv::Mat& image) const;

  /// Scores every candidate box (tight person boxes in image pixels, e.g. from stixels): the window of
  /// hog_window_for_box(box) is resampled to 64x128 (with an 8-pixel context margin; outside the image it is
  /// mirrored, as in detect()) and scored by the SVM. One result per box, in input order, no threshold, no NMS.
  /// Throws std::invalid_argument for a bad image or a box that is not finite with x1 > x0, y1 > y0.
  std::vector<HOGDetection> score_windows(const cv::Mat& image, const std::vector<Eigen::Vector4d>& boxes) const;

  /// score_windows, then the hit threshold and NMS (best first).
  std::vector<HOGDetection> detect_windows(const cv::Mat& image, const std::vector<Eigen::Vector4d>& boxes) const;

  /// The configuration this detector was built with.
  const HOGConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reference only (benchmarks, tests): OpenCV's own cv::HOGDescriptor::detectMultiScale with the default
/// people SVM on the image upscaled by `upscale` (hit threshold 0 unless given, win stride 8, scale 1.05,
/// groupRectangles with final threshold 2, as OpenCV's defaults), windows mapped back to image pixels.
/// Returns the raw windows (box = window: not tightened, no NMS) with the weights OpenCV reports as svm_score
/// and score = 1 / (1 + exp(-weight)) (not calibrated).
std::vector<HOGDetection> hog_opencv_detect_multiscale(const cv::Mat& image, double upscale = 1.0,
                                                       double hit_threshold = 0.0);

}  // namespace holoscene::detect
