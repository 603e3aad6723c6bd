// Scene-geometry and containment factors and the score rule of the context model (geometry.hpp).
#include "holoscene/context/geometry.hpp"
#include "holoscene/core/memory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace holoscene::context {

namespace {

bool positive_finite(const Eigen::VectorXd& v) { return v.allFinite() && (v.array() > 0).all(); }

// r of a box of log height log_h and foot row foot (normalised) for horizon row vh; NaN: foot above it.
double r_value(double log_h, double foot, double vh) {
  const double d = foot - vh;
  return d > kMinFoot ? log_h - std::log(d) : std::numeric_limits<double>::quiet_NaN();
}

double log_height(const double* box, double height) { return std::log(std::max(box[3] - box[1], 1e-3) / height); }

int cell_of(double r) {
  if (std::isnan(r)) return kRBins;
  const double x = (r - kRLo) / (kRHi - kRLo) * kRBins;
  return x >= kRBins - 1 ? kRBins - 1 : x > 0 ? static_cast<int>(x) : 0;
}

bool has(const std::vector<Eigen::VectorXd>& per_class, int c) {
  return c >= 0 && c < static_cast<int>(per_class.size()) && per_class[static_cast<std::size_t>(c)].size() > 0;
}

}  // namespace

void GeometryModel::check() const {
  if (!(std::isfinite(horizon_mean) && std::isfinite(horizon_std) && horizon_std > 0))
    throw std::invalid_argument("geometry: horizon must be [mean, std > 0], finite");
  if (r_any.size() != kRBins + 1 || !positive_finite(r_any))
    throw std::invalid_argument("geometry: r_any must hold " + std::to_string(kRBins + 1) + " probabilities > 0");
  if (ground.size() != r_prob.size() || cont_prob.size() != r_prob.size())
    throw std::invalid_argument("geometry: r_prob, ground and cont_prob must have one entry per class");
  for (const auto& v : r_prob)
    if (v.size() != 0 && (v.size() != kRBins + 1 || !positive_finite(v)))
      throw std::invalid_argument("geometry: r_prob rows must hold " + std::to_string(kRBins + 1) +
                                  " probabilities > 0");
  for (const auto& v : cont_prob)
    if (v.size() != 0 && (v.size() != kContBins || !positive_finite(v)))
      throw std::invalid_argument("geometry: cont_prob rows must hold " + std::to_string(kContBins) +
                                  " probabilities > 0");
}

// Boxes are [x0, y0, x1, y1] in pixels; a NaN or inverted box would silently give factors of 1.
static void check_boxes(const Boxes& b, const char* where) {
  for (Eigen::Index i = 0; i < b.rows(); ++i)
    if (!(b.row(i).allFinite() && b(i, 2) >= b(i, 0) && b(i, 3) >= b(i, 1)))
      throw std::invalid_argument(std::string(where) + ": boxes row " + std::to_string(i) +
                                  " must be finite [x0, y0, x1, y1] with x1 >= x0 and y1 >= y0");
}

Eigen::VectorXd containment(const Boxes& b, const std::vector<int>& rank) {
  const Eigen::Index n = b.rows();
  check_boxes(b, "containment");
  if (!rank.empty() && static_cast<Eigen::Index>(rank.size()) != n)
    throw std::invalid_argument("containment: rank must have one entry per box");
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double area = std::max((b(i, 2) - b(i, 0)) * (b(i, 3) - b(i, 1)), 1e-9);
    double best = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == i || (!rank.empty() && !(rank[std::size_t(j)] < rank[std::size_t(i)]))) continue;
      const double ix = std::max(std::min(b(i, 2), b(j, 2)) - std::max(b(i, 0), b(j, 0)), 0.0);
      const double iy = std::max(std::min(b(i, 3), b(j, 3)) - std::max(b(i, 1), b(j, 1)), 0.0);
      best = std::max(best, ix * iy / area);
    }
    out[i] = std::min(best, 1.0);
  }
  return out;
}

constexpr int kMaxHorizonGrid = 10000;  // far finer than the posterior needs (default 81)

GeometryFactors geometry_factors(const GeometryModel& g, const Boxes& boxes, const std::vector<int>& cls,
                                 const Eigen::VectorXd& scores, double height, double outlier, int grid) {
  const Eigen::Index n = boxes.rows();
  if (static_cast<Eigen::Index>(cls.size()) != n || scores.size() != n)
    throw std::invalid_argument("geometry_factors: boxes, classes and scores must have the same length");
  if (!(std::isfinite(height) && height > 0))
    throw std::invalid_argument("geometry_factors: height must be finite and > 0");
  check_boxes(boxes, "geometry_factors");
  if (grid < 2 || grid > kMaxHorizonGrid)
    throw std::invalid_argument("geometry_factors: grid must be in [2, " + std::to_string(kMaxHorizonGrid) + "]");
  // ratio and logt: grid x n doubles each
  check_memory("geometry_factors of " + std::to_string(n) + " detections on a horizon grid of " +
                   std::to_string(grid),
               2.0 * 8.0 * double(grid) * double(n));
  if (!(outlier >= 0 && outlier <= 1)) throw std::invalid_argument("geometry_factors: outlier must be in [0, 1]");
  GeometryFactors out{Eigen::VectorXd::Ones(n), Eigen::VectorXd::Ones(n), g.horizon_mean};
  if (n == 0) return out;
  const double mu = g.horizon_mean, sd = g.horizon_std;
  Eigen::VectorXd s(n), log_h(n), foot(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    s[i] = std::isnan(scores[i]) ? 0.0 : std::clamp(scores[i], 0.0, 1.0);
    log_h[i] = log_height(boxes.row(i).data(), height);
    foot[i] = boxes(i, 3) / height;
  }

  // ratio(k, i) = p_class / p_any of detection i's cell at horizon row k; logt = log of its posterior term.
  Eigen::VectorXd vh(grid), logpost(grid);
  Eigen::MatrixXd ratio = Eigen::MatrixXd::Ones(grid, n), logt = Eigen::MatrixXd::Zero(grid, n);
  for (int k = 0; k < grid; ++k) {
    vh[k] = mu + sd * (-4.0 + 8.0 * k / (grid - 1));
    const double z = (vh[k] - mu) / sd;
    logpost[k] = -0.5 * z * z;
    for (Eigen::Index i = 0; i < n; ++i) {
      const int c = cls[std::size_t(i)];
      if (!has(g.r_prob, c)) continue;
      const int cell = cell_of(r_value(log_h[i], foot[i], vh[k]));
      ratio(k, i) = g.r_prob[std::size_t(c)][cell] / g.r_any[cell];
      if (g.ground[std::size_t(c)]) {
        logt(k, i) = std::log(s[i] * ratio(k, i) + 1.0 - s[i]);
        logpost[k] += logt(k, i);
      }
    }
  }
  const double eps = outlier;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!has(g.r_prob, cls[std::size_t(i)])) continue;
    const Eigen::VectorXd loo = logpost - logt.col(i);  // the detection's own term left out
    const Eigen::ArrayXd w = (loo.array() - loo.maxCoeff()).exp();
    const double expect = (w * ratio.col(i).array()).sum() / w.sum();
    out.geometry[i] = 1.0 + (1.0 - eps) * (expect - 1.0);
  }
  const Eigen::ArrayXd p = (logpost.array() - logpost.maxCoeff()).exp();
  out.horizon = (p * vh.array()).sum() / p.sum();

  // Containment within each class: inside a higher-scoring detection of the same class.
  std::vector<int> classes(cls.begin(), cls.end());
  std::sort(classes.begin(), classes.end());
  classes.erase(std::unique(classes.begin(), classes.end()), classes.end());
  for (const int c : classes) {
    if (!has(g.cont_prob, c)) continue;
    std::vector<Eigen::Index> idx;
    for (Eigen::Index i = 0; i < n; ++i)
      if (cls[std::size_t(i)] == c) idx.push_back(i);
    if (idx.size() < 2) continue;
    std::vector<int> by_score(idx.size());
    std::iota(by_score.begin(), by_score.end(), 0);
    std::stable_sort(by_score.begin(), by_score.end(),  // best score first; ties keep the input order
                     [&](int x, int y) { return s[idx[std::size_t(x)]] > s[idx[std::size_t(y)]]; });
    std::vector<int> rank(idx.size());
    for (std::size_t r = 0; r < by_score.size(); ++r) rank[std::size_t(by_score[r])] = static_cast<int>(r);
    Boxes b(static_cast<Eigen::Index>(idx.size()), 4);
    for (std::size_t k = 0; k < idx.size(); ++k) b.row(Eigen::Index(k)) = boxes.row(idx[k]);
    const Eigen::VectorXd cont = containment(b, rank);
    const Eigen::VectorXd& prob = g.cont_prob[std::size_t(c)];
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const int cell = std::min(static_cast<int>(cont[Eigen::Index(k)] * kContBins), kContBins - 1);
      out.containment[idx[k]] = 1.0 + (1.0 - eps) * (prob[cell] / prob[0] - 1.0);
    }
  }
  return out;
}

Rescored rescore(double score, double lr, double f_geo, double f_cont, const ScoreModel& m, double beta) {
  if (std::isnan(score)) score = 0.0;
  lr = std::isnan(lr) ? 1.0 : std::isinf(lr) && lr > 0 ? 1e12 : lr;
  const double lg = std::log(f_geo), lc = std::log(f_cont);
  const double s = std::min(std::max(score, 1e-6), 1.0 - 1e-6);
  double v, ratio;
  if (m.calibrated) {
    const double log_f = m.c * std::log(std::clamp(lr, 1e-12, 1e12)) + (m.d * lg + m.e * lc);
    const double z = m.a + m.b * std::log(s / (1.0 - s)) + log_f;
    v = 1.0 / (1.0 + std::exp(-std::clamp(z, -700.0, 700.0)));
    ratio = std::exp(std::min(log_f, 700.0));
  } else {
    // x^0.5 as a square root and x^1 as x: the powers numpy's x ** beta computes for these exponents
    const double p = beta == 0.5 ? std::sqrt(lr) : beta == 1.0 ? lr : std::pow(lr, beta);
    const double extra = beta * lg + beta * lc;
    ratio = extra != 0.0 ? p * std::exp(extra) : p;
    v = s * ratio / (s * ratio + 1.0 - s);
    if (!std::isfinite(v)) v = score;
  }
  return {std::min(std::max(v, 0.0), 1.0), ratio};
}

}  // namespace holoscene::context
