#pragma once
/// @file onnx_detector.hpp
/// Learned object detectors (YOLOv5 / YOLOv8 ONNX exports) run through OpenCV DNN.
///
/// The pipeline is: letterbox the image to a square network input (aspect kept, grey 114 padding, centred),
/// RGB, values scaled by 1/255, one forward pass, then decode_yolo(): score threshold, box mapping back to the
/// original image (undo the letterbox, clip), class-wise non-maximum suppression. The decode is a free
/// function, so it can be tested on a hand-made output tensor without a network.
///
/// Output layouts (one image, batch 1):
///  - YOLOv5: [1, N, 5 + nc], one row per candidate: cx, cy, w, h, objectness, nc class scores;
///    score = objectness x class score.
///  - YOLOv8: [1, 4 + nc, N], one column per candidate: cx, cy, w, h, nc class scores; score = class score.
///
/// Auto-detection rule (YoloLayout::Auto): the output must be a 3-D float tensor [1, A, B]. A detector emits
/// far more candidates than attributes, so the longer of the two axes is the candidate axis: A > B is YOLOv5
/// (rows are candidates), B > A is YOLOv8 (columns are candidates); A == B is ambiguous and rejected (set the
/// layout explicitly). The attribute axis must then hold at least one class: B >= 6 for YOLOv5, A >= 5 for
/// YOLOv8. Anything else (other rank, batch != 1, too few attributes) is not a supported layout and throws
/// std::invalid_argument naming the shape. An explicit layout skips the longer-axis rule only.
///
/// Boxes are in pixels of the original image, [x0, y0, x1, y1] with x1/y1 exclusive, clipped to
/// [0, width] x [0, height]. Scores must come out of the network in [0, 1] (sigmoid-activated exports, as
/// the official YOLOv5/YOLOv8 exports are).

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace holoscene::detect {

/// How the detector output is laid out (see the file comment).
enum class YoloLayout {
  Auto,  ///< decided from the output shape: the longer axis holds the candidates
  V5,    ///< [1, N, 5 + nc]: cx, cy, w, h, objectness, class scores
  V8,    ///< [1, 4 + nc, N]: cx, cy, w, h, class scores
};

/// "auto", "v5", "v8".
std::string to_string(YoloLayout layout);
/// Inverse of to_string(); throws std::invalid_argument ("layout must be one of auto, v5, v8, got ...").
YoloLayout parse_yolo_layout(const std::string& name);

/// Geometry of a letterbox: the source image scaled by `scale` (aspect kept) to
/// resized_width x resized_height and placed at (pad_x, pad_y) inside an input_size x input_size square.
/// A network-input pixel coordinate u maps back to the source as (u - pad_x) / scale.
struct Letterbox {
  int src_width = 0;       ///< width of the original image (pixels)
  int src_height = 0;      ///< height of the original image (pixels)
  int input_size = 0;      ///< side of the square network input (pixels)
  double scale = 1.0;      ///< network-input pixels per source pixel, min(S / W, S / H)
  int resized_width = 0;   ///< round(W * scale), at most input_size
  int resized_height = 0;  ///< round(H * scale), at most input_size
  int pad_x = 0;           ///< left padding, floor((S - resized_width) / 2)
  int pad_y = 0;           ///< top padding, floor((S - resized_height) / 2)
};

/// The letterbox of a src_width x src_height image into an input_size square. Throws std::invalid_argument
/// unless all three are > 0.
Letterbox make_letterbox(int src_width, int src_height, int input_size);

/// The letterboxed image: `image` (CV_8UC3, any size matching lb.src_*) resized with bilinear interpolation
/// to resized_width x resized_height and centred on an input_size square filled with (114, 114, 114).
/// Throws std::invalid_argument if the image type or size does not match.
cv::Mat apply_letterbox(const cv::Mat& image, const Letterbox& lb);

/// Thresholds of decode_yolo().
struct YoloDecodeParams {
  float conf = 0.25f;                   ///< a candidate is kept when its score >= conf, in [0, 1]
  float iou = 0.45f;                    ///< NMS drops a box whose IoU with a kept box of its class is > iou, in [0, 1]
  YoloLayout layout = YoloLayout::Auto; ///< output layout (Auto: see the file comment)

  /// Throws std::invalid_argument naming the field ("conf must be in [0, 1], got 1.5").
  void validate() const;
};

/// One detection of decode_yolo() / ONNXDetector::detect().
struct YoloDetection {
  int class_id = -1;  ///< index into the class list, in [0, nc)
  float score = 0;    ///< objectness x class score (YOLOv5) or class score (YOLOv8), in [0, 1]
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< box in original-image pixels, clipped, x1/y1 exclusive
};

/// Shape of a detector output once its layout is known.
struct YoloOutputInfo {
  YoloLayout layout = YoloLayout::Auto;  ///< V5 or V8 (never Auto)
  int num_candidates = 0;                ///< N
  int num_classes = 0;                   ///< nc
};

/// The layout and sizes of `output` (a CV_32F tensor) under `requested` (see the file comment). Throws
/// std::invalid_argument naming the shape when it is neither layout (or ambiguous under Auto).
YoloOutputInfo yolo_output_info(const cv::Mat& output, YoloLayout requested);

/// Decodes one raw detector output: score threshold (score >= conf), boxes from (cx, cy, w, h) in
/// network-input pixels mapped back through `lb` and clipped to the source image, then class-wise greedy
/// NMS (IoU > iou suppresses the lower-scored box of the same class; boxes of different classes never
/// suppress each other). Each candidate keeps its best class (ties: the lowest class id). Result sorted by
/// score, descending (ties: candidate order). Throws std::invalid_argument for an unsupported layout, for
/// invalid params, and for a candidate that passes the threshold with a non-finite or negative-size box or a
/// score outside [0, 1] (not a sigmoid-activated export).
std::vector<YoloDetection> decode_yolo(const cv::Mat& output, const Letterbox& lb, const YoloDecodeParams& params);

/// Settings of ONNXDetector.
struct ONNXDetectorConfig {
  int input_size = 640;                 ///< side of the square network input (pixels), in [32, 8192]
  float conf = 0.25f;                   ///< score threshold, in [0, 1]
  float iou = 0.45f;                    ///< NMS IoU threshold, in [0, 1]
  YoloLayout layout = YoloLayout::Auto; ///< output layout

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// A YOLOv5/YOLOv8 ONNX model loaded with cv::dnn::readNetFromONNX. The constructor runs one forward pass on
/// a blank (114) input to check that the model runs at config.input_size and that its output is a supported
/// layout, so a bad model fails when it is loaded, not on the first image. detect() is serialised with a
/// mutex (a cv::dnn::Net is not re-entrant), so one instance may be shared between threads.
class ONNXDetector {
 public:
  /// Throws std::runtime_error ("cannot read ONNX model '<path>': ...") if the file cannot be opened,
  /// std::invalid_argument if it is not a model OpenCV DNN can load and run at input_size, if its output is
  /// neither layout, or if the config is invalid; every message names the path.
  explicit ONNXDetector(const std::string& model_path, const ONNXDetectorConfig& config = {});
  ~ONNXDetector();
  ONNXDetector(const ONNXDetector&) = delete;
  ONNXDetector& operator=(const ONNXDetector&) = delete;

  /// Detects objects in an RGB image (CV_8UC3) or a grey one (CV_8UC1, replicated to RGB), non-empty.
  /// Throws std::invalid_argument for another type or an empty image.
  std::vector<YoloDetection> detect(const cv::Mat& image) const;

  /// The raw output of one forward pass on a letterboxed image (for inspection; detect() decodes it).
  cv::Mat forward(const cv::Mat& image, Letterbox* lb = nullptr) const;

  const ONNXDetectorConfig& config() const;  ///< the configuration this detector was built with
  const std::string& model_path() const;     ///< the model file
  YoloOutputInfo output_info() const;        ///< layout (resolved), candidates and classes of the output

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace holoscene::detect
