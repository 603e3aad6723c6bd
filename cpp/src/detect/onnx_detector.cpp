#include "holoscene/detect/onnx_detector.hpp"

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <numeric>
#include <stdexcept>

#include "../core/format.hpp"

namespace holoscene::detect {

using holoscene::detail::format_number;

namespace {

std::string shape_text(const cv::Mat& m) {
  std::string s = "[";
  if (m.dims <= 2 && m.channels() > 1) {  // a plain 2-D Mat with channels: rows, cols, channels
    s += std::to_string(m.rows) + ", " + std::to_string(m.cols) + ", " + std::to_string(m.channels());
  } else {
    for (int i = 0; i < m.dims; ++i) s += (i ? ", " : "") + std::to_string(m.size[i]);
  }
  return s + "]";
}

void check_unit(float v, const char* name) {
  if (!(v >= 0.0f && v <= 1.0f))
    throw std::invalid_argument(std::string(name) + " must be in [0, 1], got " + format_number(v, 7));
}

double iou(const YoloDetection& a, const YoloDetection& b) {
  const double ix = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
  const double iy = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  if (ix <= 0.0 || iy <= 0.0) return 0.0;
  const double inter = ix * iy;
  const double uni = (a.x1 - a.x0) * (a.y1 - a.y0) + (b.x1 - b.x0) * (b.y1 - b.y0) - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

}  // namespace

std::string to_string(YoloLayout layout) {
  switch (layout) {
    case YoloLayout::V5: return "v5";
    case YoloLayout::V8: return "v8";
    default: return "auto";
  }
}

YoloLayout parse_yolo_layout(const std::string& name) {
  if (name == "auto") return YoloLayout::Auto;
  if (name == "v5") return YoloLayout::V5;
  if (name == "v8") return YoloLayout::V8;
  throw std::invalid_argument("layout must be one of auto, v5, v8, got '" + name + "'");
}

Letterbox make_letterbox(int src_width, int src_height, int input_size) {
  if (src_width <= 0 || src_height <= 0)
    throw std::invalid_argument("image size must be > 0, got " + std::to_string(src_width) + " x " +
                                std::to_string(src_height));
  if (input_size <= 0) throw std::invalid_argument("input_size must be > 0, got " + std::to_string(input_size));
  Letterbox lb;
  lb.src_width = src_width;
  lb.src_height = src_height;
  lb.input_size = input_size;
  lb.scale = std::min(static_cast<double>(input_size) / src_width, static_cast<double>(input_size) / src_height);
  lb.resized_width = std::clamp(static_cast<int>(std::lround(src_width * lb.scale)), 1, input_size);
  lb.resized_height = std::clamp(static_cast<int>(std::lround(src_height * lb.scale)), 1, input_size);
  lb.pad_x = (input_size - lb.resized_width) / 2;
  lb.pad_y = (input_size - lb.resized_height) / 2;
  return lb;
}

cv::Mat apply_letterbox(const cv::Mat& image, const Letterbox& lb) {
  if (image.type() != CV_8UC3) throw std::invalid_argument("image must be 8-bit RGB (CV_8UC3)");
  if (image.cols != lb.src_width || image.rows != lb.src_height)
    throw std::invalid_argument("image is " + std::to_string(image.cols) + " x " + std::to_string(image.rows) +
                                ", the letterbox was made for " + std::to_string(lb.src_width) + " x " +
                                std::to_string(lb.src_height));
  cv::Mat out(lb.input_size, lb.input_size, CV_8UC3, cv::Scalar(114, 114, 114));
  cv::Mat roi = out(cv::Rect(lb.pad_x, lb.pad_y, lb.resized_width, lb.resized_height));
  if (lb.resized_width == image.cols && lb.resized_height == image.rows)
    image.copyTo(roi);
  else
    cv::resize(image, roi, roi.size(), 0, 0, cv::INTER_LINEAR);
  return out;
}

void YoloDecodeParams::validate() const {
  check_unit(conf, "conf");
  check_unit(iou, "iou");
  if (layout != YoloLayout::Auto && layout != YoloLayout::V5 && layout != YoloLayout::V8)
    throw std::invalid_argument("layout must be one of auto, v5, v8");
}

void ONNXDetectorConfig::validate() const {
  if (input_size < 32 || input_size > 8192)
    throw std::invalid_argument("input_size must be in [32, 8192], got " + std::to_string(input_size));
  YoloDecodeParams{conf, iou, layout}.validate();
}

YoloOutputInfo yolo_output_info(const cv::Mat& output, YoloLayout requested) {
  const std::string why = "detector output must be [1, N, 5 + nc] (YOLOv5) or [1, 4 + nc, N] (YOLOv8)";
  if (output.empty()) throw std::invalid_argument(why + ", got an empty tensor");
  if (output.depth() != CV_32F || output.channels() != 1)
    throw std::invalid_argument(why + " of 32-bit floats, got another element type");
  if (output.dims != 3 || output.size[0] != 1)
    throw std::invalid_argument(why + ", got shape " + shape_text(output));
  const int a = output.size[1], b = output.size[2];
  YoloLayout layout = requested;
  if (layout == YoloLayout::Auto) {
    if (a == b)
      throw std::invalid_argument("detector output shape " + shape_text(output) +
                                  " is ambiguous (as many candidates as attributes): set layout to v5 or v8");
    layout = a > b ? YoloLayout::V5 : YoloLayout::V8;
  }
  YoloOutputInfo info;
  info.layout = layout;
  if (layout == YoloLayout::V5) {
    if (b < 6)
      throw std::invalid_argument(why + "; as YOLOv5 the last axis needs >= 6 values (cx, cy, w, h, objectness, "
                                  "classes), got shape " + shape_text(output));
    info.num_candidates = a;
    info.num_classes = b - 5;
  } else {
    if (a < 5)
      throw std::invalid_argument(why + "; as YOLOv8 the middle axis needs >= 5 values (cx, cy, w, h, classes), "
                                  "got shape " + shape_text(output));
    info.num_candidates = b;
    info.num_classes = a - 4;
  }
  return info;
}

std::vector<YoloDetection> decode_yolo(const cv::Mat& output_in, const Letterbox& lb,
                                       const YoloDecodeParams& params) {
  params.validate();
  if (lb.src_width <= 0 || lb.src_height <= 0 || lb.input_size <= 0 || !(lb.scale > 0.0) || !std::isfinite(lb.scale))
    throw std::invalid_argument("letterbox must have positive sizes and scale (use make_letterbox)");
  const YoloOutputInfo info = yolo_output_info(output_in, params.layout);
  const cv::Mat output = output_in.isContinuous() ? output_in : output_in.clone();
  const float* data = output.ptr<float>();
  const int n = info.num_candidates, nc = info.num_classes;
  const bool v5 = info.layout == YoloLayout::V5;
  const int stride_attr = v5 ? 1 : n;            // step between two attributes of one candidate
  const int stride_cand = v5 ? 5 + nc : 1;       // step between two candidates
  const int first_class = v5 ? 5 : 4;

  std::vector<YoloDetection> cand;
  for (int j = 0; j < n; ++j) {
    const float* c = data + static_cast<size_t>(j) * stride_cand;
    auto attr = [&](int k) { return c[static_cast<size_t>(k) * stride_attr]; };
    const float obj = v5 ? attr(4) : 1.0f;
    if (!(obj >= 0.0f && obj <= 1.0f))
      throw std::invalid_argument("candidate " + std::to_string(j) + ": objectness must be in [0, 1], got " +
                                  format_number(obj, 7) + " (the model must output sigmoid scores)");
    int best = 0;
    float best_score = -1.0f;
    for (int k = 0; k < nc; ++k) {
      const float s = attr(first_class + k);
      if (!(s >= 0.0f && s <= 1.0f))
        throw std::invalid_argument("candidate " + std::to_string(j) + ": class " + std::to_string(k) +
                                    " score must be in [0, 1], got " + format_number(s, 7) +
                                    " (the model must output sigmoid scores)");
      if (s > best_score) {
        best_score = s;
        best = k;
      }
    }
    const float score = obj * best_score;
    if (score < params.conf) continue;
    const double cx = attr(0), cy = attr(1), w = attr(2), h = attr(3);
    if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(w) || !std::isfinite(h) || w < 0.0 || h < 0.0)
      throw std::invalid_argument("candidate " + std::to_string(j) + ": box (cx, cy, w, h) must be finite with "
                                  "w, h >= 0, got (" + format_number(cx, 7) + ", " + format_number(cy, 7) + ", " +
                                  format_number(w, 7) + ", " + format_number(h, 7) + ")");
    YoloDetection d;
    d.class_id = best;
    d.score = score;
    d.x0 = std::clamp((cx - 0.5 * w - lb.pad_x) / lb.scale, 0.0, static_cast<double>(lb.src_width));
    d.y0 = std::clamp((cy - 0.5 * h - lb.pad_y) / lb.scale, 0.0, static_cast<double>(lb.src_height));
    d.x1 = std::clamp((cx + 0.5 * w - lb.pad_x) / lb.scale, 0.0, static_cast<double>(lb.src_width));
    d.y1 = std::clamp((cy + 0.5 * h - lb.pad_y) / lb.scale, 0.0, static_cast<double>(lb.src_height));
    cand.push_back(d);
  }

  // Highest score first; equal scores keep the candidate order.
  std::vector<size_t> order(cand.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t k) { return cand[i].score > cand[k].score; });
  std::vector<YoloDetection> kept;
  for (size_t i : order) {
    bool suppressed = false;
    for (const auto& k : kept) {
      if (k.class_id == cand[i].class_id && iou(k, cand[i]) > params.iou) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(cand[i]);
  }
  return kept;
}

struct ONNXDetector::Impl {
  std::string path;
  ONNXDetectorConfig config;
  mutable cv::dnn::Net net;
  mutable std::mutex mutex;
  YoloOutputInfo info;

  // One forward pass of a letterboxed RGB image (caller holds the mutex).
  cv::Mat run(const cv::Mat& boxed) const {
    cv::Mat blob = cv::dnn::blobFromImage(boxed, 1.0 / 255.0, cv::Size(), cv::Scalar(), /*swapRB=*/false,
                                          /*crop=*/false, CV_32F);
    try {
      net.setInput(blob);
      std::vector<cv::Mat> outs;
      net.forward(outs, net.getUnconnectedOutLayersNames());
      if (outs.empty()) throw std::invalid_argument("ONNX model '" + path + "' produced no output");
      return outs[0].clone();
    } catch (const cv::Exception& e) {
      throw std::invalid_argument("ONNX model '" + path + "' cannot run at input_size " +
                                  std::to_string(config.input_size) + ": " + e.err);
    }
  }
};

namespace {
cv::Mat to_rgb(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("image must not be empty");
  if (image.type() == CV_8UC3) return image;
  if (image.type() == CV_8UC1) {
    cv::Mat rgb;
    cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
    return rgb;
  }
  throw std::invalid_argument("image must be 8-bit RGB (CV_8UC3) or grey (CV_8UC1)");
}
}  // namespace

ONNXDetector::ONNXDetector(const std::string& model_path, const ONNXDetectorConfig& config)
    : impl_(std::make_unique<Impl>()) {
  config.validate();
  impl_->path = model_path;
  impl_->config = config;
  {
    std::ifstream f(model_path, std::ios::binary);
    if (!f) throw std::runtime_error("cannot read ONNX model '" + model_path + "': " + std::strerror(errno));
  }
  try {
    impl_->net = cv::dnn::readNetFromONNX(model_path);
  } catch (const cv::Exception& e) {
    throw std::invalid_argument("'" + model_path + "' is not an ONNX model OpenCV DNN can load: " + e.err);
  }
  if (impl_->net.empty()) throw std::invalid_argument("'" + model_path + "' holds an empty network");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // A blank input checks that the model runs at this size and has a supported output layout.
  cv::Mat blank(config.input_size, config.input_size, CV_8UC3, cv::Scalar(114, 114, 114));
  cv::Mat out = impl_->run(blank);
  try {
    impl_->info = yolo_output_info(out, config.layout);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("ONNX model '" + model_path + "': " + e.what());
  }
}

ONNXDetector::~ONNXDetector() = default;

cv::Mat ONNXDetector::forward(const cv::Mat& image, Letterbox* lb_out) const {
  cv::Mat rgb = to_rgb(image);
  Letterbox lb = make_letterbox(rgb.cols, rgb.rows, impl_->config.input_size);
  cv::Mat boxed = apply_letterbox(rgb, lb);
  if (lb_out) *lb_out = lb;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->run(boxed);
}

std::vector<YoloDetection> ONNXDetector::detect(const cv::Mat& image) const {
  Letterbox lb;
  cv::Mat out = forward(image, &lb);
  const auto& c = impl_->config;
  try {
    return decode_yolo(out, lb, YoloDecodeParams{c.conf, c.iou, c.layout});
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("ONNX model '" + impl_->path + "': " + e.what());
  }
}

const ONNXDetectorConfig& ONNXDetector::config() const { return impl_->config; }
const std::string& ONNXDetector::model_path() const { return impl_->path; }
YoloOutputInfo ONNXDetector::output_info() const { return impl_->info; }

}  // namespace holoscene::detect
