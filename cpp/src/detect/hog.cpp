#include "holoscene/detect/hog.hpp"

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "holoscene/core/memory.hpp"
#include "../core/format.hpp"
#include "../core/parallel.hpp"

namespace holoscene::detect {

using holoscene::detail::format_number;

namespace {

constexpr int kWinW = 64;   // the default people model's window
constexpr int kWinH = 128;
constexpr int kContext = 8;  // context margin (pixels at window scale) around a scored window
constexpr double kSerialWork = 1.0e6;  // pyramid pixels (all levels) below which detect() runs serially

// Where the person sits in the 64x128 window of the default people model. Measured with
// benchmarks/hog_pedestrians.py --measure-geometry: the median over the best full-image detections of
// rendered people 60-150 px tall (tight box / window), see benchmarks/RESULTS-detect.md.
constexpr HOGWindowGeometry kGeometry{0.593, 0.728, 0.473};

void require_image(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("image must not be empty");
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3)
    throw std::invalid_argument("image must be 8-bit with 1 or 3 channels (CV_8UC1 or CV_8UC3), got type " +
                                std::to_string(image.type()));
}

}  // namespace

HOGWindowGeometry hog_window_geometry() { return kGeometry; }

Eigen::Vector4d hog_tight_box(const Eigen::Vector4d& window) {
  const double w = window[2] - window[0], h = window[3] - window[1];
  const double cx = 0.5 * (window[0] + window[2]), cy = window[1] + kGeometry.center_y_fraction * h;
  const double tw = kGeometry.width_fraction * w, th = kGeometry.height_fraction * h;
  return {cx - 0.5 * tw, cy - 0.5 * th, cx + 0.5 * tw, cy + 0.5 * th};
}

Eigen::Vector4d hog_window_for_box(const Eigen::Vector4d& box) {
  const double h = (box[3] - box[1]) / kGeometry.height_fraction, w = h * kWinW / kWinH;
  const double cx = 0.5 * (box[0] + box[2]), top = 0.5 * (box[1] + box[3]) - kGeometry.center_y_fraction * h;
  return {cx - 0.5 * w, top, cx + 0.5 * w, top + h};
}

double box_iou(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const double iw = std::max(0.0, std::min(a[2], b[2]) - std::max(a[0], b[0]));
  const double ih = std::max(0.0, std::min(a[3], b[3]) - std::max(a[1], b[1]));
  const double inter = iw * ih;
  const double uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

std::vector<int> non_maximum_suppression(const std::vector<Eigen::Vector4d>& boxes,
                                         const std::vector<double>& scores, double iou_threshold) {
  if (boxes.size() != scores.size())
    throw std::invalid_argument("scores must have one value per box, got " + std::to_string(scores.size()) +
                                " for " + std::to_string(boxes.size()) + " boxes");
  std::vector<int> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<int> kept;
  for (int i : order) {
    bool keep = true;
    for (int k : kept)
      if (box_iou(boxes[i], boxes[k]) > iou_threshold) {
        keep = false;
        break;
      }
    if (keep) kept.push_back(i);
  }
  return kept;
}

void HOGConfig::validate() const {
  if (!(upscale > 0.0) || !std::isfinite(upscale))
    throw std::invalid_argument("upscale must be > 0, got " + format_number(upscale));
  if (!(scale_step > 1.0) || !std::isfinite(scale_step))
    throw std::invalid_argument("scale_step must be > 1, got " + format_number(scale_step));
  if (stride <= 0 || stride % 8 != 0)
    throw std::invalid_argument("stride must be a positive multiple of 8, got " + std::to_string(stride));
  if (border < 0 || border % 8 != 0)
    throw std::invalid_argument("border must be a non-negative multiple of 8, got " + std::to_string(border));
  if (!std::isfinite(hit_threshold))
    throw std::invalid_argument("hit_threshold must be finite, got " + format_number(hit_threshold));
  if (!(nms_iou > 0.0 && nms_iou <= 1.0))
    throw std::invalid_argument("nms_iou must be in (0, 1], got " + format_number(nms_iou));
  if (!(min_height > 0.0) || !std::isfinite(min_height))
    throw std::invalid_argument("min_height must be > 0, got " + format_number(min_height));
  if (!std::isfinite(max_height))
    throw std::invalid_argument("max_height must be finite (<= 0: no limit), got " + format_number(max_height));
  if (max_height > 0.0 && max_height < min_height)
    throw std::invalid_argument("max_height must be >= min_height (or <= 0: no limit), got " +
                                format_number(max_height) + " < " + format_number(min_height));
  if (!(calibration_slope > 0.0) || !std::isfinite(calibration_slope))
    throw std::invalid_argument("calibration_slope must be > 0, got " + format_number(calibration_slope));
  if (!std::isfinite(calibration_offset))
    throw std::invalid_argument("calibration_offset must be finite, got " + format_number(calibration_offset));
}

struct HOGPedestrianDetector::Impl {
  HOGConfig config;
  cv::HOGDescriptor hog;  // default: 64x128 window, 16x16 blocks, 8x8 stride and cells, 9 bins
  std::vector<float> weights;
  double bias = 0.0;

  explicit Impl(const HOGConfig& c) : config(c) {
    c.validate();
    std::vector<float> svm = cv::HOGDescriptor::getDefaultPeopleDetector();
    hog.setSVMDetector(svm);
    const size_t n = hog.getDescriptorSize();
    if (svm.size() != n + 1) throw std::runtime_error("unexpected size of OpenCV's default people detector");
    weights.assign(svm.begin(), svm.begin() + static_cast<std::ptrdiff_t>(n));
    bias = svm[n];  // HOGDescriptor::detect scores a window as bias + w . x
  }

  double calibrated(double s) const {
    return 1.0 / (1.0 + std::exp(-(config.calibration_slope * s + config.calibration_offset)));
  }

  HOGDetection make(const Eigen::Vector4d& window, double s) const {
    HOGDetection d;
    d.window = window;
    d.box = hog_tight_box(window);
    d.svm_score = s;
    d.score = calibrated(s);
    return d;
  }

  // The image resampled by `s` (area averaging when shrinking, bilinear when enlarging).
  static cv::Mat rescale(const cv::Mat& image, cv::Size size, double s) {
    cv::Mat out;
    if (size == image.size())
      out = image;
    else
      cv::resize(image, out, size, 0, 0, s < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
    return out;
  }

  std::vector<HOGDetection> nms(std::vector<HOGDetection> dets) const {
    std::vector<Eigen::Vector4d> boxes;
    std::vector<double> scores;
    for (const auto& d : dets) {
      boxes.push_back(d.box);
      scores.push_back(d.svm_score);
    }
    std::vector<HOGDetection> out;
    for (int i : non_maximum_suppression(boxes, scores, config.nms_iou)) out.push_back(dets[i]);
    return out;
  }
};

HOGPedestrianDetector::HOGPedestrianDetector(const HOGConfig& config) : impl_(std::make_unique<Impl>(config)) {}
HOGPedestrianDetector::~HOGPedestrianDetector() = default;

const HOGConfig& HOGPedestrianDetector::config() const { return impl_->config; }

std::vector<HOGDetection> HOGPedestrianDetector::detect(const cv::Mat& image) const {
  require_image(image);
  const HOGConfig& c = impl_->config;
  // Pyramid level k resamples the image by s_k = upscale / scale_step^k; a window there is 128 / s_k image
  // pixels tall and its person height_fraction of that.
  std::vector<double> scales;
  for (int k = 0;; ++k) {
    const double s = c.upscale / std::pow(c.scale_step, k);
    const int w = static_cast<int>(std::lround(image.cols * s)), h = static_cast<int>(std::lround(image.rows * s));
    if (w < 1 || h < 1 || w + 2 * c.border < kWinW || h + 2 * c.border < kWinH) break;
    const double person = kGeometry.height_fraction * kWinH / s;
    if (c.max_height > 0.0 && person > c.max_height) break;
    if (person >= c.min_height) scales.push_back(s);
    if (k > 10000) break;  // unreachable with scale_step > 1 and a finite image; a guard only
  }
  std::vector<std::vector<HOGDetection>> per_level(scales.size());
  // A small image (a stereo hypothesis's region: ~10^5 px over all levels) runs its levels serially: waking
  // the thread team and its spin-wait after the loop cost more than the levels' work (on a loaded machine
  // twice the CPU time and wall time of one thread, measured on the street sequences).
  double work = 0.0;
  for (double s : scales) work += image.cols * s * image.rows * s;
  const int serial_below = work < kSerialWork ? std::numeric_limits<int>::max() : 2;
  detail::parallel_for(0, static_cast<int>(scales.size()), [&](int k) {
    const double s = scales[k];
    const cv::Size size(static_cast<int>(std::lround(image.cols * s)), static_cast<int>(std::lround(image.rows * s)));
    cv::Mat level = Impl::rescale(image, size, s);
    std::vector<cv::Point> hits;
    std::vector<double> w;
    impl_->hog.detect(level, hits, w, c.hit_threshold, cv::Size(c.stride, c.stride), cv::Size(c.border, c.border));
    // Map back with the level's exact per-axis factors (the rounded size differs slightly from s).
    const double fx = static_cast<double>(image.cols) / size.width, fy = static_cast<double>(image.rows) / size.height;
    for (size_t i = 0; i < hits.size(); ++i) {
      Eigen::Vector4d win(hits[i].x * fx, hits[i].y * fy, (hits[i].x + kWinW) * fx, (hits[i].y + kWinH) * fy);
      per_level[k].push_back(impl_->make(win, w[i]));
    }
  }, 1, serial_below);
  std::vector<HOGDetection> all;
  for (auto& v : per_level) all.insert(all.end(), v.begin(), v.end());
  return impl_->nms(std::move(all));
}

std::vector<HOGDetection> HOGPedestrianDetector::score_windows(const cv::Mat& image,
                                                                const std::vector<Eigen::Vector4d>& boxes) const {
  require_image(image);
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& b = boxes[i];
    if (!b.allFinite() || !(b[2] > b[0]) || !(b[3] > b[1]))
      throw std::invalid_argument("boxes[" + std::to_string(i) + "] must be finite with x1 > x0 and y1 > y0, got [" +
                                  format_number(b[0]) + ", " + format_number(b[1]) + ", " + format_number(b[2]) +
                                  ", " + format_number(b[3]) + "]");
    // A box of 1e15 px overflowed the int crop size (an OpenCV assertion); far-away boxes need a mirrored
    // crop that spans the image and the box (and its context margin): budgeted before allocating.
    if (b.cwiseAbs().maxCoeff() > 1e9)
      throw std::invalid_argument("boxes[" + std::to_string(i) + "] must lie within 1e9 px of the image, got [" +
                                  format_number(b[0]) + ", " + format_number(b[1]) + ", " + format_number(b[2]) +
                                  ", " + format_number(b[3]) + "]");
    const double span_x = std::max(b[2], double(image.cols)) - std::min(b[0], 0.0) + 0.5 * (b[2] - b[0]);
    const double span_y = std::max(b[3], double(image.rows)) - std::min(b[1], 0.0) + 0.5 * (b[3] - b[1]);
    check_memory("HOG crop of boxes[" + std::to_string(i) + "]", span_x * span_y * image.channels());
  }
  std::vector<HOGDetection> out(boxes.size());
  const std::vector<cv::Point> at{cv::Point(kContext, kContext)};
  const cv::Size patch_size(kWinW + 2 * kContext, kWinH + 2 * kContext);
  detail::parallel_for(0, static_cast<int>(boxes.size()), [&](int i) {
    const Eigen::Vector4d win = hog_window_for_box(boxes[i]);
    const double s = kWinH / (win[3] - win[1]);  // image -> window scale
    const double m = kContext / s;  // the context margin in image pixels
    cv::Mat patch;
    if (s >= 1.0) {
      // Enlarging: bilinear resampling placed exactly (mirrored outside the image, as detect() pads).
      const cv::Matx23d M(s, 0.0, -(win[0] - m) * s, 0.0, s, -(win[1] - m) * s);
      cv::warpAffine(image, patch, M, patch_size, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    } else {
      // Shrinking: area averaging of the window and margin cut at whole pixels (off by < 1 window pixel).
      const int x0 = static_cast<int>(std::lround(win[0] - m)), y0 = static_cast<int>(std::lround(win[1] - m));
      const int x1 = std::max(x0 + 1, static_cast<int>(std::lround(win[2] + m)));
      const int y1 = std::max(y0 + 1, static_cast<int>(std::lround(win[3] + m)));
      const int cx0 = std::clamp(x0, 0, image.cols - 1), cy0 = std::clamp(y0, 0, image.rows - 1);
      const int cx1 = std::clamp(x1, cx0 + 1, image.cols), cy1 = std::clamp(y1, cy0 + 1, image.rows);
      cv::Mat crop;
      cv::copyMakeBorder(image(cv::Rect(cx0, cy0, cx1 - cx0, cy1 - cy0)), crop, std::max(0, cy0 - y0),
                         std::max(0, y1 - cy1), std::max(0, cx0 - x0), std::max(0, x1 - cx1), cv::BORDER_REFLECT_101);
      cv::resize(crop, patch, patch_size, 0, 0, cv::INTER_AREA);
    }
    std::vector<float> desc;
    impl_->hog.compute(patch, desc, cv::Size(8, 8), cv::Size(0, 0), at);
    double score = impl_->bias;
    for (size_t j = 0; j < desc.size(); ++j) score += static_cast<double>(desc[j]) * impl_->weights[j];
    out[i] = impl_->make(win, score);
  }, 4);
  return out;
}

std::vector<HOGDetection> HOGPedestrianDetector::detect_windows(const cv::Mat& image,
                                                                 const std::vector<Eigen::Vector4d>& boxes) const {
  std::vector<HOGDetection> scored = score_windows(image, boxes), hits;
  for (const auto& d : scored)
    if (d.svm_score >= impl_->config.hit_threshold) hits.push_back(d);
  return impl_->nms(std::move(hits));
}

std::vector<HOGDetection> hog_opencv_detect_multiscale(const cv::Mat& image, double upscale, double hit_threshold) {
  require_image(image);
  if (!(upscale > 0.0) || !std::isfinite(upscale))
    throw std::invalid_argument("upscale must be > 0, got " + format_number(upscale));
  cv::Mat big;
  cv::resize(image, big, cv::Size(), upscale, upscale, upscale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::HOGDescriptor hog;
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  std::vector<cv::Rect> rects;
  std::vector<double> weights;
  hog.detectMultiScale(big, rects, weights, hit_threshold, cv::Size(8, 8), cv::Size(), 1.05, 2.0, false);
  std::vector<HOGDetection> out;
  const double fx = static_cast<double>(image.cols) / big.cols, fy = static_cast<double>(image.rows) / big.rows;
  for (size_t i = 0; i < rects.size(); ++i) {
    HOGDetection d;
    const cv::Rect& r = rects[i];
    d.window = Eigen::Vector4d(r.x * fx, r.y * fy, (r.x + r.width) * fx, (r.y + r.height) * fy);
    d.box = d.window;
    d.svm_score = i < weights.size() ? weights[i] : 0.0;
    d.score = 1.0 / (1.0 + std::exp(-d.svm_score));
    out.push_back(d);
  }
  return out;
}

}  // namespace holoscene::detect
