#include "holoscene/detect/bow_classifier.hpp"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <stdexcept>

#include "../core/format.hpp"
#include "../core/parallel.hpp"

namespace holoscene::detect {

using holoscene::detail::format_number;

namespace {

constexpr const char* kFormat = "holoscene.bow_classifier";
constexpr int kVersion = 1;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

std::string crop_name(size_t i) { return "crops[" + std::to_string(i) + "]"; }

void check_crop(const cv::Mat& crop, const std::string& name) {
  require(!crop.empty(), name + " must not be empty");
  require(crop.type() == CV_8UC1 || crop.type() == CV_8UC3,
          name + " must be uint8 grey (H, W) or RGB (H, W, 3)");
}

// Grey crop_size x crop_size image of a crop.
cv::Mat normalise_crop(const cv::Mat& crop, int size) {
  cv::Mat grey;
  if (crop.channels() == 3)
    cv::cvtColor(crop, grey, cv::COLOR_RGB2GRAY);
  else
    grey = crop;
  if (grey.rows == size && grey.cols == size) return grey.clone();
  cv::Mat out;
  const bool shrink = grey.rows * grey.cols > size * size;
  cv::resize(grey, out, cv::Size(size, size), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

// Grid keypoints whose descriptor window is patch_size pixels wide. OpenCV's SIFT (calcSIFTDescriptor at
// octave 0) makes each of its 4x4 cells 3 * (size / 2) pixels wide, so the window is 6 * size pixels and
// size = patch_size / 6; ORB's sampling pattern spans patchSize pixels itself.
std::vector<cv::KeyPoint> grid_keypoints(const BowConfig& c) {
  std::vector<cv::KeyPoint> kps;
  const float half = c.patch_size / 2.0f;
  const float size = c.descriptor == "sift" ? c.patch_size / 6.0f : static_cast<float>(c.patch_size);
  for (float y = half; y + half <= c.crop_size + 1e-3f; y += c.grid_step)
    for (float x = half; x + half <= c.crop_size + 1e-3f; x += c.grid_step)
      kps.emplace_back(cv::Point2f(x - 0.5f, y - 0.5f), size, 0.0f);
  return kps;
}

int svm_kernel_type(const std::string& k) {
  if (k == "rbf") return cv::ml::SVM::RBF;
  if (k == "linear") return cv::ml::SVM::LINEAR;
  return cv::ml::SVM::CHI2;
}

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Seeds the calling thread's cv::theRNG() (as cv::RNG(seed) does: seed 0 becomes 0xffffffff, since a zero
// state would only ever draw zeros) and restores the caller's generator when training ends.
struct SeededTheRNG {
  cv::RNG saved = cv::theRNG();
  void seed(std::uint64_t s) { cv::theRNG() = cv::RNG(s); }
  ~SeededTheRNG() { cv::theRNG() = saved; }
};

}  // namespace

void BowConfig::validate() const {
  require(vocabulary_size >= 2, "vocabulary_size must be >= 2, got " + std::to_string(vocabulary_size));
  require(descriptor == "sift" || descriptor == "orb",
          "descriptor must be one of 'sift', 'orb', got '" + descriptor + "'");
  require(crop_size >= 16 && crop_size <= 512, "crop_size must be in [16, 512], got " + std::to_string(crop_size));
  require(grid_step >= 1, "grid_step must be >= 1, got " + std::to_string(grid_step));
  require(pyramid_levels >= 1 && pyramid_levels <= 3,
          "pyramid_levels must be in [1, 3], got " + std::to_string(pyramid_levels));
  require(patch_size >= 4, "patch_size must be >= 4, got " + std::to_string(patch_size));
  require(patch_size <= crop_size, "patch_size must be <= crop_size (" + std::to_string(crop_size) + "), got " +
                                       std::to_string(patch_size));
  require(max_kmeans_descriptors >= vocabulary_size,
          "max_kmeans_descriptors must be >= vocabulary_size (" + std::to_string(vocabulary_size) + "), got " +
              std::to_string(max_kmeans_descriptors));
  require(kmeans_iterations >= 1, "kmeans_iterations must be >= 1, got " + std::to_string(kmeans_iterations));
  require(kmeans_attempts >= 1, "kmeans_attempts must be >= 1, got " + std::to_string(kmeans_attempts));
  require(svm_kernel == "rbf" || svm_kernel == "linear" || svm_kernel == "chi2",
          "svm_kernel must be one of 'rbf', 'linear', 'chi2', got '" + svm_kernel + "'");
  require(std::isfinite(svm_c) && svm_c > 0, "svm_c must be > 0, got " + format_number(svm_c));
  require(std::isfinite(svm_gamma) && svm_gamma > 0, "svm_gamma must be > 0, got " + format_number(svm_gamma));
  require(std::isfinite(score_scale) && score_scale > 0, "score_scale must be > 0, got " + format_number(score_scale));
}

cv::Mat crop_box(const cv::Mat& image, const cv::Vec4d& box) {
  for (int k = 0; k < 4; ++k) require(std::isfinite(box[k]), "box must be 4 finite numbers");
  const int x0 = std::max(0, static_cast<int>(std::floor(box[0])));
  const int y0 = std::max(0, static_cast<int>(std::floor(box[1])));
  const int x1 = std::min(image.cols, static_cast<int>(std::ceil(box[2])));
  const int y1 = std::min(image.rows, static_cast<int>(std::ceil(box[3])));
  require(x1 > x0 && y1 > y0, "box [" + format_number(box[0]) + ", " + format_number(box[1]) + ", " +
                                  format_number(box[2]) + ", " + format_number(box[3]) +
                                  "] has no pixel inside the " + std::to_string(image.cols) + "x" +
                                  std::to_string(image.rows) + " image");
  return image(cv::Rect(x0, y0, x1 - x0, y1 - y0));
}

BowClassifier::Features BowClassifier::features(const cv::Mat& crop) const {
  cv::Mat img = normalise_crop(crop, config_.crop_size);
  std::vector<cv::KeyPoint> kps = grid_keypoints(config_);
  cv::Mat desc;
  if (config_.descriptor == "sift") {
    auto sift = cv::SIFT::create();
    sift->compute(img, kps, desc);
  } else {
    // One pyramid level, no border margin beyond the patch: the grid keypoints all stay.
    const int edge = std::max(1, config_.patch_size / 2 + 1);
    auto orb = cv::ORB::create(static_cast<int>(kps.size()), 1.2f, 1, edge, 0, 2, cv::ORB::HARRIS_SCORE,
                               config_.patch_size);
    cv::Mat bits;
    orb->compute(img, kps, bits);
    desc.create(bits.rows, bits.cols * 8, CV_32F);
    for (int r = 0; r < bits.rows; ++r) {
      const uint8_t* b = bits.ptr<uint8_t>(r);
      float* d = desc.ptr<float>(r);
      for (int j = 0; j < bits.cols * 8; ++j) d[j] = static_cast<float>((b[j >> 3] >> (j & 7)) & 1);
    }
  }
  if (desc.type() != CV_32F && !desc.empty()) desc.convertTo(desc, CV_32F);
  Features f;
  f.desc = desc;
  f.pts.reserve(kps.size());
  for (const auto& kp : kps) f.pts.push_back(kp.pt);  // compute() keeps only the described keypoints
  return f;
}

int BowClassifier::feature_size() const {
  int cells = 0;
  for (int l = 0; l < config_.pyramid_levels; ++l) cells += 1 << (2 * l);
  return vocabulary_.rows * cells;
}

cv::Mat BowClassifier::histogram(const cv::Mat& crop) const {
  check_crop(crop, "crop");
  return words_histogram(features(crop));
}

cv::Mat BowClassifier::words_histogram(const Features& f) const {
  const int K = vocabulary_.rows;
  const int L = config_.pyramid_levels;
  cv::Mat hist = cv::Mat::zeros(1, feature_size(), CV_32F);
  if (f.desc.empty()) return hist;
  // Nearest word of each descriptor (squared L2; ties go to the lower index).
  cv::Mat dist;
  cv::batchDistance(f.desc, vocabulary_, dist, CV_32F, cv::noArray(), cv::NORM_L2SQR);
  float* h = hist.ptr<float>(0);
  std::vector<int> count(hist.cols / K, 0);
  for (int r = 0; r < dist.rows; ++r) {
    const float* d = dist.ptr<float>(r);
    const int word = static_cast<int>(std::min_element(d, d + K) - d);
    int base = 0;  // first cell of level l
    for (int l = 0; l < L; ++l) {
      const int n = 1 << l;
      const int cx = std::min(n - 1, static_cast<int>((f.pts[r].x + 0.5f) * n / config_.crop_size));
      const int cy = std::min(n - 1, static_cast<int>((f.pts[r].y + 0.5f) * n / config_.crop_size));
      const int cell = base + cy * n + cx;
      h[cell * K + word] += 1.0f;
      ++count[cell];
      base += n * n;
    }
  }
  const float norm = 1.0f / std::sqrt(static_cast<float>(count.size()));
  for (size_t cell = 0; cell < count.size(); ++cell) {
    if (!count[cell]) continue;
    const float n = static_cast<float>(count[cell]);
    for (int k = 0; k < K; ++k) h[cell * K + k] = std::sqrt(h[cell * K + k] / n) * norm;
  }
  return hist;
}

cv::Mat BowClassifier::histograms(const std::vector<cv::Mat>& crops) const {
  for (size_t i = 0; i < crops.size(); ++i) check_crop(crops[i], crop_name(i));
  cv::Mat out(static_cast<int>(crops.size()), feature_size(), CV_32F);
  detail::parallel_for(0, static_cast<int>(crops.size()), [&](int i) { histogram(crops[i]).copyTo(out.row(i)); },
                       8, 32);
  return out;
}

double BowClassifier::raw_decision(const float* x) const {
  const int F = support_vectors_.cols;
  const double gamma = config_.svm_gamma;
  double sum = -rho_;
  for (int i = 0; i < support_vectors_.rows; ++i) {
    const float* v = support_vectors_.ptr<float>(i);
    double k = 0.0;
    if (config_.svm_kernel == "linear") {
      for (int j = 0; j < F; ++j) k += static_cast<double>(v[j]) * x[j];
    } else if (config_.svm_kernel == "rbf") {
      for (int j = 0; j < F; ++j) {
        const double d = static_cast<double>(v[j]) - x[j];
        k += d * d;
      }
      k = std::exp(-gamma * k);
    } else {  // chi2, as OpenCV: exp(-gamma * sum (x - y)^2 / (x + y)), 0/0 terms 0
      for (int j = 0; j < F; ++j) {
        const double a = v[j], b = x[j], s = a + b;
        if (s > 0) k += (a - b) * (a - b) / s;
      }
      k = std::exp(-gamma * k);
    }
    sum += alpha_.at<double>(i) * k;
  }
  return sign_ * sum;
}

std::vector<double> BowClassifier::decision(const std::vector<cv::Mat>& crops) const {
  if (crops.empty()) return {};
  cv::Mat samples = histograms(crops);
  std::vector<double> out(crops.size());
  for (int i = 0; i < samples.rows; ++i) out[i] = raw_decision(samples.ptr<float>(i));
  return out;
}

std::vector<double> BowClassifier::score(const std::vector<cv::Mat>& crops) const {
  std::vector<double> d = decision(crops);
  for (double& v : d) v = sigmoid(config_.score_scale * v);
  return d;
}

std::vector<double> BowClassifier::score_boxes(const cv::Mat& image, const std::vector<cv::Vec4d>& boxes) const {
  check_crop(image, "image");
  std::vector<cv::Mat> crops;
  crops.reserve(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    try {
      crops.push_back(crop_box(image, boxes[i]));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("boxes[" + std::to_string(i) + "]: " + e.what());
    }
  }
  return score(crops);
}

int BowClassifier::support_vector_count() const { return support_vectors_.rows; }

BowClassifier BowClassifier::train(const std::vector<cv::Mat>& crops, const std::vector<int>& labels,
                                   const BowConfig& config) {
  config.validate();
  require(!crops.empty(), "crops must not be empty");
  require(labels.size() == crops.size(), "labels must have one entry per crop: got " +
                                             std::to_string(labels.size()) + " labels for " +
                                             std::to_string(crops.size()) + " crops");
  int n_pos = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    require(labels[i] == 0 || labels[i] == 1,
            "labels must be 0 or 1, got " + std::to_string(labels[i]) + " at index " + std::to_string(i));
    n_pos += labels[i];
  }
  require(n_pos > 0 && n_pos < static_cast<int>(labels.size()),
          "labels must contain both classes (0 and 1), got " + std::to_string(n_pos) + " positives of " +
              std::to_string(labels.size()));
  for (size_t i = 0; i < crops.size(); ++i) check_crop(crops[i], crop_name(i));

  SeededTheRNG seeded;
  seeded.seed(config.seed);
  BowClassifier clf;
  clf.config_ = config;

  // Descriptors of every crop (parallel; each crop's descriptors do not depend on the thread count).
  std::vector<Features> per_crop(crops.size());
  detail::parallel_for(0, static_cast<int>(crops.size()), [&](int i) { per_crop[i] = clf.features(crops[i]); },
                       8, 32);
  std::vector<cv::Mat> descs;
  for (const auto& f : per_crop) descs.push_back(f.desc);
  cv::Mat all;
  cv::vconcat(descs, all);
  require(all.rows >= config.vocabulary_size,
          "vocabulary_size (" + std::to_string(config.vocabulary_size) + ") must not exceed the number of " +
              "descriptors of the crops (" + std::to_string(all.rows) + ")");

  // Seeded subsample for k-means.
  cv::RNG rng(config.seed ^ 0x9e3779b97f4a7c15ULL);
  cv::Mat sample = all;
  if (all.rows > config.max_kmeans_descriptors) {
    std::vector<int> idx(all.rows);
    std::iota(idx.begin(), idx.end(), 0);
    for (int i = 0; i < config.max_kmeans_descriptors; ++i) std::swap(idx[i], idx[i + rng.uniform(0, all.rows - i)]);
    idx.resize(config.max_kmeans_descriptors);
    std::sort(idx.begin(), idx.end());
    sample.create(config.max_kmeans_descriptors, all.cols, CV_32F);
    for (int i = 0; i < config.max_kmeans_descriptors; ++i) all.row(idx[i]).copyTo(sample.row(i));
  }
  seeded.seed(config.seed);
  cv::Mat best_labels;
  cv::kmeans(sample, config.vocabulary_size, best_labels,
             cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, config.kmeans_iterations, 1e-4),
             config.kmeans_attempts, cv::KMEANS_PP_CENTERS, clf.vocabulary_);
  clf.vocabulary_.convertTo(clf.vocabulary_, CV_32F);

  cv::Mat samples(static_cast<int>(crops.size()), clf.feature_size(), CV_32F);
  detail::parallel_for(0, static_cast<int>(crops.size()),
                       [&](int i) { clf.words_histogram(per_crop[i]).copyTo(samples.row(i)); }, 8, 32);
  cv::Mat responses(static_cast<int>(labels.size()), 1, CV_32S);
  for (size_t i = 0; i < labels.size(); ++i) responses.at<int>(static_cast<int>(i)) = labels[i];

  cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
  svm->setType(cv::ml::SVM::C_SVC);
  svm->setKernel(svm_kernel_type(config.svm_kernel));
  svm->setC(config.svm_c);
  svm->setGamma(config.svm_gamma);
  svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 10000, 1e-6));
  auto data = cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, responses);
  seeded.seed(config.seed);
  bool ok;
  if (config.svm_auto) {
    ok = svm->trainAuto(data, 5);
    clf.config_.svm_c = svm->getC();
    clf.config_.svm_gamma = svm->getGamma();
  } else {
    ok = svm->train(data);
  }
  if (!ok || !svm->isTrained()) throw std::runtime_error("SVM training failed");
  clf.support_vectors_ = svm->getSupportVectors();
  cv::Mat alpha, svidx;
  clf.rho_ = svm->getDecisionFunction(0, alpha, svidx);
  alpha.convertTo(clf.alpha_, CV_64F);
  clf.alpha_ = clf.alpha_.reshape(1, clf.alpha_.total() ? static_cast<int>(clf.alpha_.total()) : 0);
  {  // the vectors of the (only) decision function, in the order of its weights
    cv::Mat all_sv = clf.support_vectors_, sv(static_cast<int>(svidx.total()), all_sv.cols, CV_32F);
    for (int i = 0; i < sv.rows; ++i) all_sv.row(svidx.at<int>(i)).copyTo(sv.row(i));
    clf.support_vectors_ = sv;
  }
  // Fix the sign with OpenCV's own predictions on the training set: positive = label 1.
  cv::Mat predicted;
  svm->predict(samples, predicted);
  int agree = 0;
  for (int i = 0; i < samples.rows; ++i)
    agree += (clf.raw_decision(samples.ptr<float>(i)) > 0) == (predicted.at<float>(i) > 0.5f);
  if (2 * agree < samples.rows) clf.sign_ = -1.0;
  return clf;
}

void BowClassifier::save(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  {
    cv::FileStorage fs;
    try {
      fs.open(tmp, cv::FileStorage::WRITE | cv::FileStorage::BASE64 | cv::FileStorage::FORMAT_YAML);
    } catch (const cv::Exception&) {
    }
    if (!fs.isOpened()) throw std::runtime_error("cannot write BoW model '" + path + "'");
    const BowConfig& c = config_;
    fs << "format" << kFormat << "version" << kVersion;
    fs << "config" << "{";
    fs << "vocabulary_size" << c.vocabulary_size << "descriptor" << c.descriptor << "crop_size" << c.crop_size
       << "grid_step" << c.grid_step << "patch_size" << c.patch_size << "pyramid_levels" << c.pyramid_levels << "max_kmeans_descriptors"
       << c.max_kmeans_descriptors << "kmeans_iterations" << c.kmeans_iterations << "kmeans_attempts"
       << c.kmeans_attempts << "svm_kernel" << c.svm_kernel << "svm_c" << c.svm_c << "svm_gamma" << c.svm_gamma
       << "svm_auto" << static_cast<int>(c.svm_auto) << "score_scale" << c.score_scale
       << "seed" << std::to_string(c.seed);
    fs << "}";
    fs << "vocabulary" << vocabulary_;
    fs << "svm" << "{" << "rho" << rho_ << "sign" << sign_ << "alpha" << alpha_ << "support_vectors"
       << support_vectors_ << "}";
    fs.release();
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write BoW model '" + path + "'");
  }
}

namespace {

/// OpenCV 4.6's YAML parser never returns on some malformed documents (found by fuzzing: "---L:0\n--x-\n", a
/// document marker with content on its line followed by a dash line). A model written by save() is one YAML
/// document: "%YAML:1.0", "---" on its own line, and no other line starting with "---" or "--", so anything else is
/// rejected before the parser sees it.
void check_yaml_layout(const std::string& path, const std::string& bad) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.rfind("%YAML:1.0", 0) != 0)
    throw std::invalid_argument(bad + "the first line is not '%YAML:1.0'");
  if (!std::getline(in, line) || line != "---") throw std::invalid_argument(bad + "the second line is not '---'");
  for (int no = 3; std::getline(in, line); ++no) {
    if (line.rfind("--", 0) == 0)
      throw std::invalid_argument(bad + "line " + std::to_string(no) + " starts with '--' (one YAML document only)");
  }
}

}  // namespace

BowClassifier BowClassifier::load(const std::string& path) {
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("cannot read BoW model '" + path + "': no such file or not readable");
    std::fclose(f);
  }
  const std::string bad = "'" + path + "' is not a holoscene BoW model: ";
  check_yaml_layout(path, bad);
  BowClassifier clf;
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) throw std::invalid_argument(bad + "not an OpenCV FileStorage file");
    std::string format;
    fs["format"] >> format;
    if (format != kFormat) throw std::invalid_argument(bad + "format is '" + format + "', expected " + kFormat);
    int version = 0;
    fs["version"] >> version;
    if (version != kVersion)
      throw std::invalid_argument(bad + "version " + std::to_string(version) + " (this build reads " +
                                  std::to_string(kVersion) + ")");
    cv::FileNode c = fs["config"];
    if (!c.isMap()) throw std::invalid_argument(bad + "no config");
    BowConfig& k = clf.config_;
    c["vocabulary_size"] >> k.vocabulary_size;
    c["descriptor"] >> k.descriptor;
    c["crop_size"] >> k.crop_size;
    c["grid_step"] >> k.grid_step;
    c["patch_size"] >> k.patch_size;
    c["pyramid_levels"] >> k.pyramid_levels;
    c["max_kmeans_descriptors"] >> k.max_kmeans_descriptors;
    c["kmeans_iterations"] >> k.kmeans_iterations;
    c["kmeans_attempts"] >> k.kmeans_attempts;
    c["svm_kernel"] >> k.svm_kernel;
    c["svm_c"] >> k.svm_c;
    c["svm_gamma"] >> k.svm_gamma;
    int a = 0;
    c["svm_auto"] >> a;
    k.svm_auto = a != 0;
    c["score_scale"] >> k.score_scale;
    std::string seed;
    c["seed"] >> seed;
    char* end = nullptr;
    k.seed = std::strtoull(seed.c_str(), &end, 10);
    if (seed.empty() || *end != '\0') throw std::invalid_argument(bad + "seed must be an unsigned integer, got '" + seed + "'");
    try {
      k.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(bad + "config: " + e.what());
    }
    fs["vocabulary"] >> clf.vocabulary_;
    const int dim = k.descriptor == "sift" ? 128 : 256;
    if (clf.vocabulary_.type() != CV_32F || clf.vocabulary_.rows != k.vocabulary_size ||
        clf.vocabulary_.cols != dim)
      throw std::invalid_argument(bad + "vocabulary must be " + std::to_string(k.vocabulary_size) + "x" +
                                  std::to_string(dim) + " float32");
    cv::FileNode s = fs["svm"];
    if (!s.isMap()) throw std::invalid_argument(bad + "no svm");
    s["rho"] >> clf.rho_;
    s["sign"] >> clf.sign_;
    s["alpha"] >> clf.alpha_;
    s["support_vectors"] >> clf.support_vectors_;
    const int F = clf.feature_size();
    if (clf.support_vectors_.type() != CV_32F || clf.support_vectors_.cols != F || clf.support_vectors_.rows < 1)
      throw std::invalid_argument(bad + "svm support_vectors must be n x " + std::to_string(F) + " float32");
    if (clf.alpha_.type() != CV_64F || clf.alpha_.cols != 1 || clf.alpha_.rows != clf.support_vectors_.rows)
      throw std::invalid_argument(bad + "svm alpha must be " + std::to_string(clf.support_vectors_.rows) +
                                  " x 1 float64");
    if (!(clf.sign_ == 1.0 || clf.sign_ == -1.0) || !std::isfinite(clf.rho_))
      throw std::invalid_argument(bad + "svm sign must be +1 or -1 and rho finite");
  } catch (const cv::Exception& e) {
    throw std::invalid_argument(bad + e.msg);
  }
  return clf;
}

}  // namespace holoscene::detect
