#pragma once
/// @file geometry.hpp
/// The scene-geometry and containment factors of the context model, and its per-detection score rule
/// (docs/equations.md, "Scene geometry and containment"; holoscene.context.geometry learns the model).
/// Geometry: per class a learned distribution of r = log h - log(v_f - v_h) (box height h and foot row v_f
/// normalised by the image height, v_h the horizon row) on kRBins cells of [kRLo, kRHi) plus one "above" cell
/// (foot above the horizon); the horizon's posterior on a grid combines a Gaussian prior with the ground-class
/// detections, and each detection's factor is E[p_class(r) / p_any(r)] with its own term left out.
/// Containment: the factor of a detection inside a higher-scoring one of its own class.

#include <Eigen/Core>

#include <vector>

namespace holoscene::context {

inline constexpr double kRLo = -4.0;    ///< range of the r histograms
inline constexpr double kRHi = 4.0;
inline constexpr int kRBins = 320;      ///< r cells (0.025 wide); cell kRBins is "above the horizon"
inline constexpr int kContBins = 10;    ///< containment-fraction cells of [0, 1]
inline constexpr double kMinFoot = 1e-3;  ///< v_f - v_h at most this counts as above the horizon

/// Boxes [x0, y0, x1, y1], one per row.
using Boxes = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

/// A learned geometry model over classes 0 .. C-1 (a class index is the caller's).
struct GeometryModel {
  double horizon_mean = 0.5, horizon_std = 0.1;  ///< Gaussian prior of the horizon row (normalised)
  std::vector<Eigen::VectorXd> r_prob;    ///< per class: kRBins + 1 probabilities (> 0), or empty (no factor)
  Eigen::VectorXd r_any;                  ///< the same over every labelled box (the clutter hypothesis)
  std::vector<bool> ground;               ///< per class: its detections locate the horizon
  std::vector<Eigen::VectorXd> cont_prob; ///< per class: kContBins probabilities (> 0), or empty (no factor)
  /// Throws std::invalid_argument for sizes that disagree, a std <= 0, non-finite or non-positive probabilities.
  void check() const;
};

struct GeometryFactors {
  Eigen::VectorXd geometry;     ///< per detection: (1 - eps) E[f] + eps; 1 for a class without r_prob
  Eigen::VectorXd containment;  ///< per detection: (1 - eps) p(cell) / p(cell 0) + eps; 1 without cont_prob
  double horizon = 0.5;         ///< posterior mean horizon row (the prior's mean without detections)
};

/// Largest fraction of each box's area inside another box, clipped to [0, 1]. With `rank` (one per box,
/// lower = better; empty: all boxes count) only inside a better-ranked one. Degenerate areas count as 1e-9.
Eigen::VectorXd containment(const Boxes& boxes, const std::vector<int>& rank = {});

/// Geometry and containment factors of a frame's detections: `cls` the class index per detection (-1 or
/// >= the model's classes: no factor), `scores` clipped to [0, 1] (NaN as 0), the horizon posterior on
/// `grid` rows mean +- 4 std, `outlier` = eps. Containment ranks a class's detections by score (ties: input
/// order). Throws std::invalid_argument for sizes that disagree, height <= 0, grid < 2, eps outside [0, 1].
GeometryFactors geometry_factors(const GeometryModel& model, const Boxes& boxes, const std::vector<int>& cls,
                                 const Eigen::VectorXd& scores, double height, double outlier, int grid = 81);

/// A class's score model: calibrated, logit s' = a + b logit s + c log LR + d log f_geo + e log f_cont;
/// else Bayes' rule on the odds, s' = s F / (s F + 1 - s) with F = LR^beta f_geo^beta f_cont^beta.
struct ScoreModel {
  bool calibrated = false;
  double a = 0.0, b = 1.0, c = 0.0, d = 0.0, e = 0.0;
};

struct Rescored {
  double score;  ///< the new score in [0, 1]
  double ratio;  ///< the context factor applied (F, or exp of the calibrated context terms)
};

/// One detection's new score from its detector score and its three factors (the NBP likelihood ratio LR,
/// NaN read as 1 and +inf as 1e12; f_geo; f_cont). Never NaN.
Rescored rescore(double score, double lr, double f_geo, double f_cont, const ScoreModel& model, double beta);

}  // namespace holoscene::context
