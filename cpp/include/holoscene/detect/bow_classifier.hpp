#pragma once
/// @file bow_classifier.hpp
/// Bag-of-visual-words image-crop classifier (OpenCV features2d + ml): dense descriptors on a grid of a
/// crop resized to a fixed square, a k-means vocabulary, a normalised word histogram and a two-class SVM.
/// Used to verify vehicle hypotheses (holoscene.detect.vehicle). This header uses cv::Mat and the STL only.
///
/// Pipeline of one crop:
///   1. grey (RGB input is converted with the ITU-R 601 weights), resized to crop_size x crop_size (INTER_AREA
///      when shrinking, INTER_LINEAR when enlarging);
///   2. keypoints on a regular grid: centres at patch_size/2 + k * grid_step (both axes) while the patch fits
///      inside the crop, all of diameter patch_size and angle 0 (no rotation invariance: vehicles are
///      upright), described by SIFT (128 floats) or ORB (256 bits, unpacked to 256 floats 0/1 so that the
///      k-means L2 distance is the Hamming distance);
///   3. each descriptor votes for its nearest visual word (L2) in the histogram of every spatial-pyramid
///      cell that holds its keypoint (level l of pyramid_levels: 2^l x 2^l cells; level 0 is the whole
///      crop); each cell's histogram is divided by its number of descriptors (term frequencies, L1 = 1) and
///      square-rooted (Hellinger map, unit L2 norm), and the concatenation (vocabulary_size * sum 4^l
///      values) is divided by sqrt(number of cells), so it has unit L2 norm;
///   4. a cv::ml::SVM (C_SVC; kernel rbf, linear or chi2) is trained; its decision function (support
///      vectors, weights, rho: a linear SVM is one weight vector) gives a signed value d, d > 0 = positive
///      class (label 1); the score is the logistic sigmoid 1 / (1 + exp(-score_scale * d)), a monotone
///      probability-like value in (0, 1) (not calibrated: 0.5 is the SVM's decision boundary).
///
/// Training is reproducible: cv::theRNG() of the calling thread is set to cv::RNG(seed) before the k-means++
/// initialisation and before the SVM (trainAuto's fold split), and restored afterwards; the descriptor
/// subsample for k-means draws from its own cv::RNG derived from `seed`. Every random step runs on the
/// calling thread, so the same crops, labels and config give the same model bytes.

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace holoscene::detect {

/// Parameters of a BowClassifier (validate() owns every range rule).
struct BowConfig {
  int vocabulary_size = 150;       ///< number of visual words (k of k-means), >= 2
  std::string descriptor = "sift"; ///< "sift" (128 floats) or "orb" (256 bits)
  int crop_size = 64;              ///< crops are resized to crop_size x crop_size pixels (16..512)
  int grid_step = 4;               ///< distance of neighbouring grid keypoints in pixels (>= 1)
  int patch_size = 16;             ///< descriptor window side in pixels (>= 4, <= crop_size)
  int pyramid_levels = 2;          ///< spatial pyramid: level l splits the crop into 2^l x 2^l cells (1..3)
  int max_kmeans_descriptors = 20000;  ///< k-means runs on at most this many descriptors (seeded subsample)
  int kmeans_iterations = 30;      ///< k-means iterations (>= 1)
  int kmeans_attempts = 1;         ///< k-means restarts, the most compact is kept (>= 1)
  std::string svm_kernel = "linear";  ///< "linear", "rbf" or "chi2"
  double svm_c = 10.0;             ///< SVM C (> 0); ignored with svm_auto
  double svm_gamma = 1.0;          ///< kernel gamma (> 0; rbf and chi2); ignored with svm_auto
  bool svm_auto = false;           ///< choose C (and gamma) by 5-fold cross-validation (cv::ml::SVM::trainAuto)
  double score_scale = 2.0;        ///< score = sigmoid(score_scale * decision value), > 0
  std::uint64_t seed = 0;          ///< training seed (cv::RNG(seed) for cv::theRNG() and the subsample)

  /// Throws std::invalid_argument naming the field ("vocabulary_size must be >= 2, got 1").
  void validate() const;
};

/// A trained bag-of-words classifier: vocabulary (vocabulary_size x descriptor length, CV_32F) + SVM.
/// Const methods are safe to call from several threads at once.
class BowClassifier {
 public:
  /// Train on `crops` (CV_8UC1 grey or CV_8UC3 RGB, any size >= 1x1) with `labels` (1 = positive, 0 =
  /// negative; both classes present). Throws std::invalid_argument for empty inputs, mismatched counts,
  /// bad labels or types, or a vocabulary larger than the number of descriptors.
  static BowClassifier train(const std::vector<cv::Mat>& crops, const std::vector<int>& labels,
                             const BowConfig& config);

  /// Load a model written by save(). Throws std::runtime_error naming the path if the file cannot be
  /// opened, and std::invalid_argument naming the path if its content is not a holoscene BoW model.
  static BowClassifier load(const std::string& path);

  /// Write vocabulary, SVM decision function and config to one OpenCV FileStorage YAML file (whatever the
  /// extension; matrices as base64 blocks, so floats round-trip exactly). Writes to `path`.tmp and renames
  /// it over `path`. Throws std::runtime_error naming the path when it cannot be written.
  void save(const std::string& path) const;

  /// Normalised word histogram (1 x feature_size(), CV_32F) of one crop.
  cv::Mat histogram(const cv::Mat& crop) const;
  /// Histograms of many crops, one row each (N x feature_size(), CV_32F).
  cv::Mat histograms(const std::vector<cv::Mat>& crops) const;
  /// Signed SVM decision value per crop (> 0: positive class).
  std::vector<double> decision(const std::vector<cv::Mat>& crops) const;
  /// sigmoid(score_scale * decision) per crop, in (0, 1).
  std::vector<double> score(const std::vector<cv::Mat>& crops) const;
  /// Scores of the boxes (x0, y0, x1, y1 in pixels, x1/y1 exclusive) of one image. Boxes are clipped to the
  /// image; a box with no pixel inside throws std::invalid_argument naming its index.
  std::vector<double> score_boxes(const cv::Mat& image, const std::vector<cv::Vec4d>& boxes) const;

  const BowConfig& config() const { return config_; }
  const cv::Mat& vocabulary() const { return vocabulary_; }
  int vocabulary_size() const { return vocabulary_.rows; }
  /// Length of a crop's feature vector: vocabulary_size * (1 + 4 + ... + 4^(pyramid_levels - 1)).
  int feature_size() const;
  /// Number of SVM support vectors (1 for a linear SVM, whose vectors OpenCV compresses).
  int support_vector_count() const;

 private:
  BowClassifier() = default;
  struct Features {
    cv::Mat desc;                  // one descriptor per row, CV_32F
    std::vector<cv::Point2f> pts;  // its keypoint in the crop_size x crop_size crop
  };
  Features features(const cv::Mat& crop) const;
  cv::Mat words_histogram(const Features& f) const;
  BowConfig config_;
  double raw_decision(const float* x) const;
  cv::Mat vocabulary_;            // K x D, CV_32F
  // The SVM's decision function, sign * (sum_i alpha_i kernel(sv_i, x) - rho), as cv::ml::SVM computes it
  // (for a linear kernel OpenCV compresses the support vectors into one weight vector).
  cv::Mat support_vectors_;       // n x feature_size, CV_32F
  cv::Mat alpha_;                 // n x 1, CV_64F
  double rho_ = 0.0;
  double sign_ = 1.0;             // +1 or -1: OpenCV's class order made positive = label 1
};

/// The crop an image box gives: the box clipped to the image (rounded outwards to whole pixels), as a view
/// into `image`. Throws std::invalid_argument if nothing of the box is inside the image.
cv::Mat crop_box(const cv::Mat& image, const cv::Vec4d& box);

}  // namespace holoscene::detect
