#pragma once
// The context model's particle NBP over its learned tree, in C++: the message products and the top-down
// factors are the core's kernels (holoscene/context/mixture_product.hpp); this file walks the tree the way
// holoscene.context.nbp.run_nbp does; the geometry / containment factors and the score rule are the core's
// (holoscene/context/geometry.hpp), which ContextModel.infer calls too, so both give the same numbers. The model comes from frame.json ("context", written by make_frame.py).
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "holoscene/context/geometry.hpp"
#include "holoscene/context/mixture_product.hpp"

namespace nbp {

namespace ctx = holoscene::context;

struct Detection {
  std::string category;
  Eigen::Vector4d box;  // [x0, y0, x1, y1] pixels
  double score = 0.0;
};

// The learned model: classes, the tree's merges (left node, right node, link), potentials as arrays.
struct Model {
  std::vector<std::string> classes;
  struct Merge { std::vector<std::string> left, right; std::string a, b; };
  std::vector<Merge> merges;
  std::vector<std::vector<double>> cooccurrence;  // scene counts: picks the link when the learned one is absent
  std::vector<std::vector<ctx::PairPotential>> potential;  // [i][j]: the (class i, class j) potential
  ctx::ProductOptions options;  // particles, votes, sigma, exact, proposals (the seed is set per product)
  double context_weight = 0.5;  // beta: exponent of the likelihood ratio
  double outlier = 0.0;         // eps: of the pair potentials and the geometry factors
  std::uint64_t seed = 0;
  bool has_geometry = false;    // a version 2 model's horizon / height and containment factors
  ctx::GeometryModel geometry;  // per class index (as classes)
  bool use_geometry = true, use_containment = true;
  std::vector<ctx::ScoreModel> calibration;  // per class (calibrated false: Bayes' rule with beta)
  int index(const std::string& c) const;
};

Model read_model(const cv::FileNode& node);

// A belief: per class of the node that has detections, the detection index of each particle; the weights.
struct Belief {
  std::vector<std::string> classes;
  std::vector<std::vector<long>> index;  // index[k][particle]: detection of classes[k]
  std::vector<double> weight;
};

struct Result {
  std::vector<double> ratio;  // per detection (input order): the context factor (1 for classes the model lacks)
  std::vector<double> score;  // the re-weighted score (holoscene::context::rescore)
  double horizon = -1.0;      // the inferred horizon row (normalised; -1 without a geometry model)
  std::map<std::string, int> configuration;  // class -> detection (input order) of the most consistent pair
  bool has_root = false;
  Belief root;  // the root belief (has_root false: no class of the model was detected)
};

// One frame. Throws std::invalid_argument when a class has more detections than `particles` (the Python
// leaf then resamples with NumPy's generator, which this example does not reproduce).
Result infer(const Model& model, const std::vector<Detection>& detections, double width, double height);

}  // namespace nbp
