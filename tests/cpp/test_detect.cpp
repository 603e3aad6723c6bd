// AprilTag wrapper: a real family bitmap warped into an image is detected with its id and corners.
// HOG pedestrians: a drawn person on a textured road is found with a tight box, the empty road gives nothing.
// Bag-of-visual-words classifier: two texture classes separate, the model round-trips through FileStorage.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "holoscene/core/threads.hpp"
#include "holoscene/detect/apriltag.hpp"
#include "holoscene/detect/bow_classifier.hpp"
#include "holoscene/detect/hog.hpp"

using holoscene::detect::AprilTagDetector;
using holoscene::detect::AprilTagDetectorConfig;
using holoscene::detect::apriltag_bitmap;

namespace {

// Tag bitmap scaled by `s` (nearest), warped into a 480x640 mid-grey image by H (dst <- src).
cv::Mat render(int id, int s, const cv::Matx33d& H) {
  cv::Mat bmp = apriltag_bitmap("tag36h11", id), big;
  cv::resize(bmp, big, cv::Size(), s, s, cv::INTER_NEAREST);
  cv::Mat out(480, 640, CV_8UC1, cv::Scalar(128));
  cv::warpPerspective(big, out, cv::Mat(H), out.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
  return out;
}

cv::Point2d apply(const cv::Matx33d& H, double x, double y) {
  cv::Vec3d p = H * cv::Vec3d(x, y, 1.0);
  return {p[0] / p[2], p[1] / p[2]};
}

}  // namespace

TEST(AprilTagBitmap, Tag36h11HasWhiteBorderAndBlackSquare) {
  cv::Mat b = apriltag_bitmap("tag36h11", 7);
  ASSERT_EQ(b.rows, 10);
  ASSERT_EQ(b.cols, 10);
  ASSERT_EQ(b.type(), CV_8UC1);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(b.at<uint8_t>(0, i), 255);
    EXPECT_EQ(b.at<uint8_t>(9, i), 255);
    EXPECT_EQ(b.at<uint8_t>(i, 0), 255);
    EXPECT_EQ(b.at<uint8_t>(i, 9), 255);
  }
  for (int i = 1; i < 9; ++i) {
    EXPECT_EQ(b.at<uint8_t>(1, i), 0);
    EXPECT_EQ(b.at<uint8_t>(8, i), 0);
  }
  // Different ids have different payloads.
  EXPECT_GT(cv::norm(b, apriltag_bitmap("tag36h11", 8), cv::NORM_L1), 0.0);
}

TEST(AprilTagBitmap, RejectsBadArguments) {
  EXPECT_THROW(apriltag_bitmap("tag99h1", 0), std::invalid_argument);
  EXPECT_THROW(apriltag_bitmap("tag36h11", -1), std::invalid_argument);
  EXPECT_THROW(apriltag_bitmap("tag36h11", 587), std::invalid_argument);
  EXPECT_NO_THROW(apriltag_bitmap("tag36h11", 586));
}

TEST(AprilTagDetector, DetectsWarpedTagWithIdAndCorners) {
  const int s = 16;  // pixels per cell
  // A rotation + perspective warp of the tag image into the frame.
  cv::Matx33d H(0.9, -0.25, 250.0,
                0.2, 0.85, 120.0,
                0.0002, 0.0001, 1.0);
  cv::Mat img = render(42, s, H);
  AprilTagDetector det;
  auto dets = det.detect(img);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].id, 42);
  EXPECT_EQ(dets[0].hamming, 0);
  EXPECT_GT(dets[0].decision_margin, 20.0f);
  // Black square edges in source pixel coordinates (pixel centres at integers).
  const double lo = 1 * s - 0.5, hi = 9 * s - 0.5;
  // Ideal corners (-1,1),(1,1),(1,-1),(-1,-1) = bottom-left, bottom-right, top-right, top-left of the tag.
  const cv::Point2d expected[4] = {apply(H, lo, hi), apply(H, hi, hi), apply(H, hi, lo), apply(H, lo, lo)};
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(dets[0].corners(k, 0), expected[k].x, 1.0) << "corner " << k;
    EXPECT_NEAR(dets[0].corners(k, 1), expected[k].y, 1.0) << "corner " << k;
  }
  cv::Point2d c = apply(H, 0.5 * (lo + hi), 0.5 * (lo + hi));
  EXPECT_NEAR(dets[0].center.x(), c.x, 1.0);
  EXPECT_NEAR(dets[0].center.y(), c.y, 1.0);
}

TEST(AprilTagDetector, PoseOfARenderedTagMatchesTheTruth) {
  using holoscene::detect::AprilTagPoseParams;
  // Tag frame: x right, y down, z into the tag; printed bitmap side 0.2 m -> black square 0.16 m.
  const double fx = 525, cx = 319.5, cy = 239.5, side = 0.2;
  const double a = 25.0 * M_PI / 180.0;
  Eigen::Matrix3d R = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitX())).toRotationMatrix();
  Eigen::Vector3d t(0.12, -0.05, 1.1);
  const int s = 20, n = 10 * s;  // source image: 20 px per cell
  // Source pixel (u, v) -> tag plane (x, y): pixel edges at -0.5 and n - 0.5.
  Eigen::Matrix3d A;
  A << side / n, 0, (0.5 * side / n) - side / 2, 0, side / n, (0.5 * side / n) - side / 2, 0, 0, 1;
  Eigen::Matrix3d P;
  P.col(0) = R.col(0);
  P.col(1) = R.col(1);
  P.col(2) = t;
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fx, cy, 0, 0, 1;
  Eigen::Matrix3d He = K * P * A;
  cv::Matx33d H;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) H(i, j) = He(i, j);
  cv::Mat img = render(99, s, H);
  AprilTagDetector det;
  auto d = det.detect(img, AprilTagPoseParams{0.8 * side, fx, fx, cx, cy});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].id, 99);
  ASSERT_TRUE(d[0].has_pose);
  EXPECT_LT((d[0].T_cam_tag.block<3, 1>(0, 3) - t).norm(), 0.01);
  Eigen::Matrix3d dR = d[0].T_cam_tag.block<3, 3>(0, 0).transpose() * R;
  EXPECT_LT(std::acos(std::min(1.0, (dR.trace() - 1) / 2)) * 180 / M_PI, 2.0);
  // Without pose parameters no pose is reported; bad parameters throw.
  EXPECT_FALSE(det.detect(img)[0].has_pose);
  EXPECT_THROW(det.detect(img, AprilTagPoseParams{0.0, fx, fx, cx, cy}), std::invalid_argument);
  EXPECT_THROW(det.detect(img, AprilTagPoseParams{0.1, -1, fx, cx, cy}), std::invalid_argument);
}

TEST(AprilTagDetector, NothingInBlankImageAndRejectsBadInput) {
  AprilTagDetector det;
  cv::Mat blank(240, 320, CV_8UC1, cv::Scalar(200));
  EXPECT_TRUE(det.detect(blank).empty());
  EXPECT_THROW(det.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(det.detect(cv::Mat(100, 100, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(det.detect(cv::Mat(100, 100, CV_32F)), std::invalid_argument);
  AprilTagDetectorConfig bad;
  bad.family = "nope";
  EXPECT_THROW(AprilTagDetector{bad}, std::invalid_argument);
  bad = {};
  bad.max_hamming = 5;
  EXPECT_THROW(AprilTagDetector{bad}, std::invalid_argument);
}

// ---- HOG pedestrians ---------------------------------------------------------------------------------

namespace {

using holoscene::detect::HOGConfig;
using holoscene::detect::HOGDetection;
using holoscene::detect::HOGPedestrianDetector;
using holoscene::detect::box_iou;

// Textured grey road: smoothed Gaussian noise around 100 with a vertical gradient (seeded).
cv::Mat road(int rows, int cols, uint64_t seed) {
  cv::Mat noise(rows, cols, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 40.0);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  cv::Mat img(rows, cols, CV_8UC1);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(100.0 + noise.at<float>(y, x) + 20.0 * y / rows - 10.0);
  return img;
}

// A standing person h pixels tall (head, torso, arms, legs) drawn dark onto `img` with its head top at
// (cx, top); returns the tight box of the drawing [x0, y0, x1, y1].
Eigen::Vector4d draw_person(cv::Mat& img, double cx, double top, double h) {
  cv::Mat mask = cv::Mat::zeros(img.size(), CV_8UC1);
  const int shift = 3, S = 1 << shift;
  auto P = [&](double x, double y) { return cv::Point(int(std::lround((cx + x * h) * S)), int(std::lround((top + y * h) * S))); };
  auto T = [&](double f) { return std::max(1, int(std::lround(f * h))); };
  for (cv::Mat* dst : {&img, &mask}) {
    const cv::Scalar c = dst == &img ? cv::Scalar(35) : cv::Scalar(255);
    cv::line(*dst, P(-0.04, 0.50), P(-0.09, 0.965), c, T(0.075), cv::LINE_AA, shift);  // legs
    cv::line(*dst, P(0.04, 0.50), P(0.09, 0.965), c, T(0.075), cv::LINE_AA, shift);
    cv::line(*dst, P(-0.09, 0.975), P(-0.14, 0.98), c, T(0.04), cv::LINE_AA, shift);  // feet
    cv::line(*dst, P(0.09, 0.975), P(0.14, 0.98), c, T(0.04), cv::LINE_AA, shift);
    std::vector<cv::Point> torso{P(-0.12, 0.17), P(0.12, 0.17), P(0.10, 0.53), P(-0.10, 0.53)};
    cv::fillPoly(*dst, std::vector<std::vector<cv::Point>>{torso}, c, cv::LINE_AA, shift);
    cv::line(*dst, P(-0.12, 0.19), P(-0.16, 0.50), c, T(0.055), cv::LINE_AA, shift);  // arms
    cv::line(*dst, P(0.12, 0.19), P(0.16, 0.50), c, T(0.055), cv::LINE_AA, shift);
    cv::line(*dst, P(0.0, 0.10), P(0.0, 0.16), c, T(0.05), cv::LINE_AA, shift);  // neck, head
    cv::ellipse(*dst, P(0.0, 0.068), cv::Size(int(0.055 * h * S), int(0.068 * h * S)), 0, 0, 360, c, -1,
                cv::LINE_AA, shift);
  }
  cv::Rect r = cv::boundingRect(mask >= 128);
  return {double(r.x), double(r.y), double(r.x + r.width), double(r.y + r.height)};
}

}  // namespace

TEST(HOGPedestrian, FindsDrawnPeopleWithTightBoxes) {
  HOGPedestrianDetector det;
  for (double h : {60.0, 90.0, 130.0}) {
    cv::Mat img = road(300, 480, 7);
    const Eigen::Vector4d truth = draw_person(img, 200 + h, 250 - h, h);
    cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
    std::vector<HOGDetection> dets = det.detect(img);
    ASSERT_FALSE(dets.empty()) << "person of " << h << " px";
    double best_tight = 0, raw_of_best = 0;
    for (const auto& d : dets) {
      EXPECT_GE(d.svm_score, det.config().hit_threshold);
      EXPECT_GT(d.score, 0.0);
      EXPECT_LE(d.score, 1.0);
      if (box_iou(d.box, truth) > best_tight) {
        best_tight = box_iou(d.box, truth);
        raw_of_best = box_iou(d.window, truth);
      }
    }
    EXPECT_GE(best_tight, 0.5) << "person of " << h << " px";
    EXPECT_GT(best_tight, raw_of_best + 0.2);  // the tight box fits the person far better than the window
  }
}

TEST(HOGPedestrian, EmptyRoadGivesNothingAndCandidatesOnThePersonScoreHighest) {
  HOGPedestrianDetector det;
  for (uint64_t seed : {1, 2, 3}) EXPECT_TRUE(det.detect(road(300, 480, seed)).empty()) << "seed " << seed;

  cv::Mat img = road(300, 480, 9);
  const Eigen::Vector4d truth = draw_person(img, 240, 120, 100);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  std::vector<Eigen::Vector4d> boxes{truth};
  for (double dx : {-180.0, -90.0, 90.0, 180.0}) boxes.push_back(truth + Eigen::Vector4d(dx, 0, dx, 0));
  std::vector<HOGDetection> scored = det.score_windows(img, boxes);
  ASSERT_EQ(scored.size(), boxes.size());
  for (size_t i = 1; i < scored.size(); ++i) EXPECT_GT(scored[0].svm_score, scored[i].svm_score + 1.0);
  std::vector<HOGDetection> hits = det.detect_windows(img, boxes);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_GE(box_iou(hits[0].box, truth), 0.5);

  // The same results with one thread or two.
  const int before = holoscene::get_num_threads();
  holoscene::set_num_threads(1);
  std::vector<HOGDetection> one = det.score_windows(img, boxes);
  holoscene::set_num_threads(2);
  std::vector<HOGDetection> two = det.score_windows(img, boxes);
  holoscene::set_num_threads(before);
  for (size_t i = 0; i < boxes.size(); ++i) EXPECT_EQ(one[i].svm_score, two[i].svm_score);
}

TEST(HOGPedestrian, GeometryNmsAndValidation) {
  const Eigen::Vector4d win(10, 20, 74, 148);
  const Eigen::Vector4d tight = holoscene::detect::hog_tight_box(win);
  EXPECT_NEAR(tight[3] - tight[1], 128 * holoscene::detect::hog_window_geometry().height_fraction, 1e-9);
  EXPECT_TRUE(holoscene::detect::hog_window_for_box(tight).isApprox(win, 1e-12));

  std::vector<Eigen::Vector4d> boxes{{0, 0, 10, 10}, {1, 0, 11, 10}, {20, 0, 30, 10}, {0, 0, 10, 10}};
  std::vector<double> scores{1.0, 2.0, 0.5, 2.0};
  std::vector<int> kept = holoscene::detect::non_maximum_suppression(boxes, scores, 0.5);
  EXPECT_EQ(kept, (std::vector<int>{1, 2}));  // 1 beats 3 on the tie (lower index), 3 and 0 overlap it

  HOGConfig bad;
  bad.stride = 12;
  EXPECT_THROW(HOGPedestrianDetector{bad}, std::invalid_argument);
  bad = {};
  bad.border = 4;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = {};
  bad.scale_step = 1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad = {};
  bad.max_height = 10.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  HOGPedestrianDetector det;
  EXPECT_THROW(det.detect(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(det.detect(cv::Mat(200, 100, CV_32F)), std::invalid_argument);
  cv::Mat img = road(200, 200, 4);
  EXPECT_THROW(det.score_windows(img, {{0, 0, std::nan(""), 10}}), std::invalid_argument);
  EXPECT_THROW(det.score_windows(img, {{5, 0, 1, 10}}), std::invalid_argument);
}

// ---- bag-of-visual-words classifier: separation, FileStorage round trip, bad inputs -----------------------------------------------------------------------
namespace {

// Two texture classes: positives = dark blobs on light background with a horizontal bar (a "vehicle"),
// negatives = vertical stripes of random widths.
std::vector<cv::Mat> bow_crops(std::vector<int>& labels, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, 255), w(2, 9), sz(24, 60);
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) {
    const int s = sz(rng);
    cv::Mat m(s, s + s / 2, CV_8UC1, cv::Scalar(200));
    if (i % 2 == 0) {
      cv::rectangle(m, cv::Rect(m.cols / 8, m.rows / 3, 3 * m.cols / 4, m.rows / 3), cv::Scalar(40), cv::FILLED);
      cv::circle(m, cv::Point(m.cols / 4, 3 * m.rows / 4), m.rows / 8 + 1, cv::Scalar(10), cv::FILLED);
      cv::circle(m, cv::Point(3 * m.cols / 4, 3 * m.rows / 4), m.rows / 8 + 1, cv::Scalar(10), cv::FILLED);
      labels.push_back(1);
    } else {
      for (int x = 0; x < m.cols;) {
        const int ww = w(rng);
        cv::rectangle(m, cv::Rect(x, 0, ww, m.rows), cv::Scalar(u(rng)), cv::FILLED);
        x += ww;
      }
      labels.push_back(0);
    }
    cv::Mat noise(m.size(), CV_8UC1);
    cv::randn(noise, 0, 8);
    cv::add(m, noise, m);
    out.push_back(m);
  }
  return out;
}

holoscene::detect::BowConfig small_bow() {
  holoscene::detect::BowConfig c;
  c.vocabulary_size = 16;
  c.kmeans_iterations = 10;
  c.seed = 3;
  return c;
}

std::string read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

}  // namespace

TEST(BowClassifier, TrainsSeparatesAndRoundTripsThroughFileStorage) {
  using holoscene::detect::BowClassifier;
  std::vector<int> labels;
  auto crops = bow_crops(labels, 60, 1);
  BowClassifier clf = BowClassifier::train(crops, labels, small_bow());
  EXPECT_EQ(clf.vocabulary_size(), 16);
  EXPECT_EQ(clf.feature_size(), 16 * 5);
  std::vector<int> test_labels;
  auto test = bow_crops(test_labels, 40, 2);
  std::vector<double> d = clf.decision(test), s = clf.score(test);
  int correct = 0;
  for (size_t i = 0; i < test.size(); ++i) {
    correct += (d[i] > 0) == (test_labels[i] == 1);
    EXPECT_GT(s[i], 0.0);
    EXPECT_LT(s[i], 1.0);
  }
  EXPECT_GE(correct, 38);

  const std::string path = ::testing::TempDir() + "bow_roundtrip.yml";
  clf.save(path);
  BowClassifier back = BowClassifier::load(path);
  EXPECT_EQ(back.config().seed, 3u);
  EXPECT_EQ(back.vocabulary_size(), 16);
  EXPECT_EQ(back.support_vector_count(), clf.support_vector_count());
  EXPECT_EQ(back.decision(test), d);  // base64 matrices: bit-exact
  const std::string path2 = ::testing::TempDir() + "bow_roundtrip2.yml";
  back.save(path2);
  EXPECT_EQ(read_all(path), read_all(path2));
  // Training again gives the same model bytes.
  const std::string path3 = ::testing::TempDir() + "bow_roundtrip3.yml";
  BowClassifier::train(crops, labels, small_bow()).save(path3);
  EXPECT_EQ(read_all(path), read_all(path3));
  std::remove(path.c_str());
  std::remove(path2.c_str());
  std::remove(path3.c_str());
}

TEST(BowClassifier, RejectsBadInputsAndFiles) {
  using holoscene::detect::BowClassifier;
  std::vector<int> labels;
  auto crops = bow_crops(labels, 10, 4);
  EXPECT_THROW(BowClassifier::train({}, {}, small_bow()), std::invalid_argument);
  EXPECT_THROW(BowClassifier::train(crops, std::vector<int>(9, 0), small_bow()), std::invalid_argument);
  EXPECT_THROW(BowClassifier::train(crops, std::vector<int>(10, 1), small_bow()), std::invalid_argument);
  auto bad = crops;
  bad[3] = cv::Mat(10, 10, CV_32F, cv::Scalar(0));
  EXPECT_THROW(BowClassifier::train(bad, labels, small_bow()), std::invalid_argument);
  auto cfg = small_bow();
  cfg.descriptor = "surf";
  EXPECT_THROW(BowClassifier::train(crops, labels, cfg), std::invalid_argument);
  EXPECT_THROW(BowClassifier::load(::testing::TempDir() + "does_not_exist.yml"), std::runtime_error);
  const std::string junk = ::testing::TempDir() + "bow_junk.yml";
  {
    std::ofstream f(junk);
    f << "%YAML:1.0\n---\nformat: nope\n";
  }
  try {
    BowClassifier::load(junk);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bow_junk.yml"), std::string::npos) << e.what();
  }
  std::remove(junk.c_str());
}
