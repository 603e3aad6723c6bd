#pragma once
/// @file mixture_product.hpp
/// Kernels of the particle NBP of the context model (docs/equations.md, "Context model"): votes sampled
/// from a learned offset interval, the product of two children's messages into pair particles (exact or by
/// importance sampling, then resampled to L particles), and the top-down context message at given boxes.
/// States are rows of kStateDim doubles (cu, cv, log h, log b); all functions are deterministic in `seed`.

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "holoscene/context/relations.hpp"

namespace holoscene::context {

/// Particles: one state per row.
using States = Eigen::Matrix<double, Eigen::Dynamic, kStateDim, Eigen::RowMajor>;
using Vec4 = Eigen::Matrix<double, kStateDim, 1>;

/// What two linked classes a and b learned about each other.
struct PairPotential {
  Vec4 lo_ab = Vec4::Constant(-1.0);  ///< interval [lo_ab, hi_ab] of state(b) - state(a), per dimension
  Vec4 hi_ab = Vec4::Constant(1.0);
  Vec4 lo_ba = Vec4::Constant(-1.0);  ///< interval of state(a) - state(b)
  Vec4 hi_ba = Vec4::Constant(1.0);
  std::array<double, kNumRelations> relation_ab{{0.2, 0.2, 0.2, 0.2, 0.2}};  ///< P(relation of a to b)
  double cooccurrence = 1.0;  ///< phi_ab in [0, 1]: how often a and b appear together (normalised)
  double volume_a = 1.0;      ///< state-space volume where a box of a may be placed at random (clutter density 1 / volume)
  double volume_b = 1.0;
  double outlier = 0.0;       ///< epsilon: probability that a co-occurring pair violates the learned relation
  /// The state box where boxes occur (the clutter density is uniform on it): the vote densities are
  /// truncated to it and renormalised, so a relation as broad as clutter scores about 1, not less.
  Vec4 box_lo = Vec4::Constant(-std::numeric_limits<double>::infinity());
  Vec4 box_hi = Vec4::Constant(std::numeric_limits<double>::infinity());
};

/// Settings of one message product.
struct ProductOptions {
  int particles = 100;         ///< L: particles kept after the product
  int votes = 8;               ///< k: votes per particle and message
  Vec4 sigma = Vec4::Constant(0.02);  ///< leaf belief standard deviation per state dimension
  bool exact = false;          ///< enumerate all pairs (else importance-sample `proposals` pairs)
  int proposals = 400;         ///< pairs drawn when not exact
  std::uint64_t seed = 0;
};

/// Pair particles of a parent belief.
struct ProductResult {
  std::vector<int> index_a, index_b;  ///< L resampled pairs (rows of the children's particles)
  std::vector<double> weight;         ///< their weights (uniform 1/L after resampling)
  int best_a = -1, best_b = -1;       ///< the most weighted pair before resampling
  double best_weight = 0.0;
  double mass = 0.0;                  ///< mean pair weight (the evidence of the product)
};

/// k votes per particle for the other class's state: particle + offset, the offsets stratified in [lo, hi]
/// (one of k equal strata per dimension, strata permuted independently per dimension). Returns (n k) rows,
/// particle i's votes in rows i k .. i k + k - 1.
States sample_votes(const States& particles, const Vec4& lo, const Vec4& hi, int votes, std::uint64_t seed);

/// Standard deviation per dimension of the kernel around a vote: the leaf belief's sigma combined with
/// Scott's bandwidth for `votes` samples of the uniform on [lo, hi] in kStateDim dimensions,
/// (hi - lo) / sqrt(12) * votes^(-1/(kStateDim + 4)); floored at 1e-3 so degenerate inputs never divide by 0.
Vec4 vote_bandwidth(const Vec4& sigma, const Vec4& lo, const Vec4& hi, int votes);

/// Likelihood ratio, against a uniform clutter density 1 / volume, of `target` under the kernel density of
/// `votes` rows [first, first + count) with bandwidth `bw`, truncated to the box [box_lo, box_hi] (the
/// density divided by its mass inside the box; infinite bounds: no truncation).
double vote_likelihood_ratio(const States& votes, int first, int count, const double* target, const Vec4& bw,
                             double volume, const Vec4& box_lo = Vec4::Constant(-std::numeric_limits<double>::infinity()),
                             const Vec4& box_hi = Vec4::Constant(std::numeric_limits<double>::infinity()));

/// Product of two children's messages (a's particles xa with weights wa, b's xb with wb) into pair
/// particles. The weight of pair (i, j) is wa_i wb_j [phi ((1 - eps) psi_ij + eps) + (1 - phi)], with
/// psi_ij = LR_{a->b}(xb_j | votes of xa_i) LR_{b->a}(xa_i | votes of xb_j) * K * P(relation(xa_i, xb_j)),
/// K = kNumRelations (a uniform relation table scores 1) and eps = pot.outlier. Exact: all pairs; else `proposals` pairs with
/// i ~ wa, j ~ wb and importance weight phi psi + (1 - phi). Then systematic resampling to L pairs.
/// Throws std::invalid_argument on empty inputs, sizes that disagree, negative or non-finite weights.
ProductResult pair_product(const States& xa, const Eigen::VectorXd& wa, const States& xb, const Eigen::VectorXd& wb,
                           const PairPotential& pot, const ProductOptions& opt);

/// Top-down context factor of each target state (boxes of class a) given the particles `sources` of a
/// linked class b with weights `ws`: f = phi ((1 - eps) S + eps) + (1 - phi), S = sum_j ws_j
/// LR_{b->a}(target | votes of source j) K P(relation(target, source_j)) / sum ws. `pot` is the (a, b) potential. Always finite, >= 0.
Eigen::VectorXd context_factor(const States& targets, const States& sources, const Eigen::VectorXd& ws,
                               const PairPotential& pot, const ProductOptions& opt);

}  // namespace holoscene::context
