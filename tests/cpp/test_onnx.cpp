// ONNX detector decode (no network): letterbox geometry, YOLOv5/YOLOv8 layouts, the auto-detection rule,
// box mapping back to the image, score threshold and class-wise NMS on hand-made output tensors.
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "holoscene/detect/onnx_detector.hpp"

using namespace holoscene::detect;

namespace {

// A (1, rows, cols) CV_32F tensor from row-major values.
cv::Mat tensor(int rows, int cols, const std::vector<float>& v) {
  int sizes[3] = {1, rows, cols};
  cv::Mat m(3, sizes, CV_32F, cv::Scalar(0));
  for (size_t i = 0; i < v.size(); ++i) m.ptr<float>()[i] = v[i];
  return m;
}

// YOLOv5 rows for a 200 x 100 image at input 64 (scale 0.32, pad_y 16); 7 attributes, 2 classes.
cv::Mat v5_output() {
  return tensor(8, 7, {
      24, 32, 16, 16, 0.9f, 0.8f, 0.1f,  // class 0, 0.72, source box (50, 25, 100, 75)
      26, 32, 16, 16, 0.8f, 0.7f, 0.2f,  // class 0, 0.56, IoU 0.78 with the first -> suppressed
      24, 32, 16, 16, 0.9f, 0.1f, 0.6f,  // class 1, 0.54, same box, other class -> kept
      10, 30, 8, 8, 0.5f, 0.4f, 0.1f,    // 0.2 < conf
      56, 20, 24, 16, 0.5f, 0.5f, 0.3f,  // class 0, 0.25 = conf -> kept, clipped to (137.5, 0, 200, 37.5)
  });
}

}  // namespace

TEST(Letterbox, KeepsAspectAndCentres) {
  Letterbox wide = make_letterbox(200, 100, 64);
  EXPECT_DOUBLE_EQ(wide.scale, 0.32);
  EXPECT_EQ(wide.resized_width, 64);
  EXPECT_EQ(wide.resized_height, 32);
  EXPECT_EQ(wide.pad_x, 0);
  EXPECT_EQ(wide.pad_y, 16);
  Letterbox tall = make_letterbox(100, 200, 64);
  EXPECT_EQ(tall.pad_x, 16);
  EXPECT_EQ(tall.pad_y, 0);
  cv::Mat img(100, 200, CV_8UC3, cv::Scalar(7, 7, 7));
  cv::Mat boxed = apply_letterbox(img, wide);
  ASSERT_EQ(boxed.rows, 64);
  ASSERT_EQ(boxed.cols, 64);
  EXPECT_EQ(boxed.at<cv::Vec3b>(0, 0), cv::Vec3b(114, 114, 114));
  EXPECT_EQ(boxed.at<cv::Vec3b>(63, 63), cv::Vec3b(114, 114, 114));
  EXPECT_EQ(boxed.at<cv::Vec3b>(16, 0), cv::Vec3b(7, 7, 7));
  EXPECT_EQ(boxed.at<cv::Vec3b>(47, 63), cv::Vec3b(7, 7, 7));
  EXPECT_THROW(make_letterbox(0, 100, 64), std::invalid_argument);
  EXPECT_THROW(apply_letterbox(cv::Mat(10, 10, CV_8UC3), wide), std::invalid_argument);
}

TEST(DecodeYolo, V5BoxesScoresNmsAndThreshold) {
  const Letterbox lb = make_letterbox(200, 100, 64);
  auto d = decode_yolo(v5_output(), lb, YoloDecodeParams{});
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].class_id, 0);
  EXPECT_EQ(d[0].score, 0.9f * 0.8f);
  EXPECT_NEAR(d[0].x0, 50, 1e-9);
  EXPECT_NEAR(d[0].y0, 25, 1e-9);
  EXPECT_NEAR(d[0].x1, 100, 1e-9);
  EXPECT_NEAR(d[0].y1, 75, 1e-9);
  EXPECT_EQ(d[1].class_id, 1);
  EXPECT_EQ(d[1].score, 0.9f * 0.6f);
  EXPECT_EQ(d[2].class_id, 0);
  EXPECT_EQ(d[2].score, 0.25f);
  EXPECT_NEAR(d[2].x0, 137.5, 1e-9);
  EXPECT_EQ(d[2].y0, 0.0);   // clipped
  EXPECT_EQ(d[2].x1, 200.0); // clipped
  EXPECT_NEAR(d[2].y1, 37.5, 1e-9);

  YoloDecodeParams loose;
  loose.iou = 0.8f;  // IoU 0.78 no longer suppresses the second candidate
  EXPECT_EQ(decode_yolo(v5_output(), lb, loose).size(), 4u);
  YoloDecodeParams strict;
  strict.conf = 0.6f;
  auto s = decode_yolo(v5_output(), lb, strict);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].score, 0.9f * 0.8f);
}

TEST(DecodeYolo, V8ColumnsOnATallImage) {
  // (1, 4 + 2, 8): columns are candidates. Tall 100 x 200 image: pad_x 16.
  const int n = 8;
  std::vector<float> v(6 * n, 0.0f);
  auto set = [&](int j, std::vector<float> attrs) {
    for (size_t k = 0; k < attrs.size(); ++k) v[k * n + j] = attrs[k];
  };
  set(0, {32, 16, 16, 16, 0.2f, 0.9f});  // class 1, box (25, 25, 75, 75)
  set(1, {32, 17, 16, 16, 0.1f, 0.8f});  // class 1, IoU 0.88 -> suppressed
  set(2, {32, 17, 16, 16, 0.7f, 0.1f});  // class 0, kept
  const cv::Mat out = tensor(6, n, v);
  const YoloOutputInfo info = yolo_output_info(out, YoloLayout::Auto);
  EXPECT_EQ(info.layout, YoloLayout::V8);
  EXPECT_EQ(info.num_candidates, n);
  EXPECT_EQ(info.num_classes, 2);
  auto d = decode_yolo(out, make_letterbox(100, 200, 64), YoloDecodeParams{});
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].class_id, 1);
  EXPECT_EQ(d[0].score, 0.9f);
  EXPECT_NEAR(d[0].x0, 25, 1e-9);
  EXPECT_NEAR(d[0].y1, 75, 1e-9);
  EXPECT_EQ(d[1].class_id, 0);
  EXPECT_NEAR(d[1].y0, 28.125, 1e-9);
}

TEST(DecodeYolo, LayoutRule) {
  EXPECT_EQ(yolo_output_info(v5_output(), YoloLayout::Auto).layout, YoloLayout::V5);
  EXPECT_EQ(yolo_output_info(v5_output(), YoloLayout::Auto).num_classes, 2);
  cv::Mat square = tensor(6, 6, {});
  EXPECT_THROW(yolo_output_info(square, YoloLayout::Auto), std::invalid_argument);  // ambiguous
  EXPECT_EQ(yolo_output_info(square, YoloLayout::V5).num_classes, 1);
  EXPECT_EQ(yolo_output_info(square, YoloLayout::V8).num_classes, 2);
  EXPECT_THROW(yolo_output_info(tensor(8, 5, {}), YoloLayout::Auto), std::invalid_argument);  // v5, no class
  EXPECT_THROW(yolo_output_info(tensor(4, 8, {}), YoloLayout::Auto), std::invalid_argument);  // v8, no class
  EXPECT_THROW(yolo_output_info(cv::Mat(8, 7, CV_32F), YoloLayout::Auto), std::invalid_argument);  // 2-D
  int sizes4[4] = {1, 2, 8, 7};
  EXPECT_THROW(yolo_output_info(cv::Mat(4, sizes4, CV_32F), YoloLayout::Auto), std::invalid_argument);
  int sizes_b2[3] = {2, 8, 7};
  EXPECT_THROW(yolo_output_info(cv::Mat(3, sizes_b2, CV_32F), YoloLayout::Auto), std::invalid_argument);
  EXPECT_EQ(parse_yolo_layout("v8"), YoloLayout::V8);
  EXPECT_THROW(parse_yolo_layout("v7"), std::invalid_argument);
}

TEST(DecodeYolo, RejectsBadValuesAndParams) {
  const Letterbox lb = make_letterbox(200, 100, 64);
  cv::Mat logits = v5_output();
  logits.ptr<float>()[4] = 3.0f;
  EXPECT_THROW(decode_yolo(logits, lb, {}), std::invalid_argument);
  YoloDecodeParams bad;
  bad.conf = 1.5f;
  EXPECT_THROW(decode_yolo(v5_output(), lb, bad), std::invalid_argument);
  ONNXDetectorConfig c;
  c.input_size = 8;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

TEST(ONNXDetector, MissingFileIsRuntimeErrorNamingThePath) {
  try {
    ONNXDetector d("/nonexistent/model.onnx");
    FAIL() << "no exception";
  } catch (const std::invalid_argument&) {
    FAIL() << "a missing file must be a runtime_error (OSError)";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.onnx"), std::string::npos);
  }
}
