// Tests of the context kernels: relations on hand-placed boxes, the exact message product against a naive
// evaluation of its definition, the sampled product against the exact one (moments), seeds and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "holoscene/context/mixture_product.hpp"
#include "holoscene/context/relations.hpp"

using namespace holoscene::context;

namespace {

States random_states(int n, std::mt19937& rng, double cv_mean) {
  std::normal_distribution<double> g(0.0, 1.0);
  States s(n, kStateDim);
  for (int i = 0; i < n; ++i) {
    s(i, 0) = 0.5 + 0.15 * g(rng);
    s(i, 1) = cv_mean + 0.05 * g(rng);
    s(i, 2) = std::log(0.1) + 0.2 * g(rng);
    s(i, 3) = std::log(0.1) + 0.2 * g(rng);
  }
  return s;
}

PairPotential potential() {
  PairPotential p;
  p.lo_ab << -0.3, 0.1, -0.5, -0.5;  // b sits 0.1 .. 0.3 below a
  p.hi_ab << 0.3, 0.3, 0.5, 0.5;
  p.lo_ba << -0.3, -0.3, -0.5, -0.5;
  p.hi_ba << 0.3, -0.1, 0.5, 0.5;
  p.relation_ab = {{0.05, 0.05, 0.6, 0.05, 0.25}};
  p.cooccurrence = 0.9;
  p.volume_a = p.volume_b = 0.5;
  p.outlier = 0.05;
  p.box_lo << 0.0, 0.0, -4.0, -4.0;
  p.box_hi << 1.0, 1.0, 0.0, 0.0;
  return p;
}

}  // namespace

TEST(ContextRelations, HandPlacedBoxes) {
  const double road[4] = {0, 200, 640, 360};
  const double car[4] = {100, 250, 200, 300};
  const double sky[4] = {0, 0, 640, 150};
  const double big[4] = {50, 220, 260, 340};
  const double side[4] = {300, 190, 400, 230};
  EXPECT_EQ(relation_of_boxes(car, road), Relation::Inside);
  EXPECT_EQ(relation_of_boxes(road, car), Relation::Around);
  EXPECT_EQ(relation_of_boxes(sky, road), Relation::Above);
  EXPECT_EQ(relation_of_boxes(road, sky), Relation::Below);
  EXPECT_EQ(relation_of_boxes(side, road), Relation::Beside);  // centre 210 inside road's rows, 25 % in it
  EXPECT_EQ(relation_of_boxes(car, big), Relation::Inside);
  // Equal boxes: inside (A not larger than B), never around.
  EXPECT_EQ(relation_of_boxes(car, car), Relation::Inside);
  // States give the same answer as boxes.
  const double s_car[4] = {150, 275, std::log(50.0), std::log(100.0)};
  const double s_road[4] = {320, 280, std::log(160.0), std::log(640.0)};
  EXPECT_EQ(relation_of_states(s_car, s_road), Relation::Inside);
}

namespace {

/// Weights of the exact product by its definition (the scalar reference kernels), pair (i, j) at i * nb + j,
/// normalised over all pairs.
std::vector<double> naive_weights(const States& xa, const Eigen::VectorXd& wa, const States& xb, const Eigen::VectorXd& wb,
                                  const PairPotential& pot, const ProductOptions& opt) {
  const States va = sample_votes(xa, pot.lo_ab, pot.hi_ab, opt.votes, opt.seed * 4 + 1);
  const States vb = sample_votes(xb, pot.lo_ba, pot.hi_ba, opt.votes, opt.seed * 4 + 2);
  const Vec4 bwa = vote_bandwidth(opt.sigma, pot.lo_ab, pot.hi_ab, opt.votes);
  const Vec4 bwb = vote_bandwidth(opt.sigma, pot.lo_ba, pot.hi_ba, opt.votes);
  std::vector<double> ref;
  double total = 0;
  for (int i = 0; i < xa.rows(); ++i)
    for (int j = 0; j < xb.rows(); ++j) {
      const double la = vote_likelihood_ratio(va, i * opt.votes, opt.votes, xb.row(j).data(), bwa, pot.volume_b, pot.box_lo, pot.box_hi);
      const double lb = vote_likelihood_ratio(vb, j * opt.votes, opt.votes, xa.row(i).data(), bwb, pot.volume_a, pot.box_lo, pot.box_hi);
      const double rel = pot.relation_ab[static_cast<int>(relation_of_states(xa.row(i).data(), xb.row(j).data()))];
      const double psi = (1 - pot.outlier) * la * lb * kNumRelations * rel + pot.outlier;
      const double w = wa[i] * wb[j] * (pot.cooccurrence * psi + 1 - pot.cooccurrence);
      ref.push_back(w);
      total += w;
    }
  for (double& w : ref) w /= total;
  return ref;
}

}  // namespace

TEST(ContextProduct, ExactMatchesNaiveDefinition) {
  std::mt19937 rng(3);
  const States xa = random_states(4, rng, 0.3), xb = random_states(5, rng, 0.5);
  Eigen::VectorXd wa(4), wb(5);
  wa << 0.1, 0.2, 0.3, 0.4;
  wb << 0.3, 0.1, 0.2, 0.2, 0.2;
  const PairPotential pot = potential();
  ProductOptions opt;
  opt.particles = 100;  // 20 pairs <= L: the exact product keeps every pair
  opt.exact = true;
  opt.seed = 5;
  const ProductResult r = pair_product(xa, wa, xb, wb, pot, opt);
  ASSERT_EQ(r.weight.size(), 20u);
  const std::vector<double> ref = naive_weights(xa, wa, xb, wb, pot, opt);
  for (std::size_t m = 0; m < ref.size(); ++m) {
    EXPECT_EQ(r.index_a[m], static_cast<int>(m / 5));
    EXPECT_EQ(r.index_b[m], static_cast<int>(m % 5));
    EXPECT_NEAR(r.weight[m], ref[m], 1e-9 + 1e-4 * ref[m]);
  }
  const auto best = std::max_element(ref.begin(), ref.end()) - ref.begin();
  EXPECT_EQ(r.best_a, static_cast<int>(best / 5));
  EXPECT_EQ(r.best_b, static_cast<int>(best % 5));
}

// The vectorised kernels on sizes off their 16-lane tiles, more votes than 8, zero weights (pairs dropped),
// boxes inside / around each other and an unbounded state box: on every build (SIMD clones, portable, aarch64).
TEST(ContextProduct, ExactMatchesNaiveOnRaggedSizesAndZeroWeights) {
  std::mt19937 rng(17);
  const int sizes[][3] = {{1, 17, 1}, {33, 7, 5}, {20, 45, 13}};
  for (const auto& size : sizes) {
    const int na = size[0], nb = size[1];
    const States xa = random_states(na, rng, 0.3);
    States xb = random_states(nb, rng, 0.5);
    for (int j = 0; j < nb / 3; ++j) {  // copies of a's boxes, alternately larger and smaller
      xb.row(j) = xa.row(j % na);
      xb(j, 2) += j % 2 ? -0.1 : 0.1;
      xb(j, 3) += j % 2 ? -0.05 : 0.05;
    }
    Eigen::VectorXd wa(na), wb(nb);
    for (int i = 0; i < na; ++i) wa[i] = i % 4 == 3 ? 0.0 : 0.1 + 0.1 * (i % 5);
    for (int j = 0; j < nb; ++j) wb[j] = j % 5 == 2 ? 0.0 : 0.2 + 0.1 * (j % 3);
    PairPotential pot = potential();
    pot.relation_ab = {{0.3, 0.1, 0.3, 0.05, 0.25}};
    if (na == 33) {  // unbounded state box
      pot.box_lo = PairPotential().box_lo;
      pot.box_hi = PairPotential().box_hi;
    }
    ProductOptions opt;
    opt.particles = na * nb;
    opt.votes = size[2];
    opt.exact = true;
    opt.seed = 2;
    const ProductResult r = pair_product(xa, wa, xb, wb, pot, opt);
    const std::vector<double> ref = naive_weights(xa, wa, xb, wb, pot, opt);
    std::size_t kept = 0;
    for (double w : ref) kept += w > 0;
    ASSERT_EQ(r.weight.size(), kept) << na << " x " << nb;
    for (std::size_t m = 0; m < r.weight.size(); ++m) {
      const double want = ref[static_cast<std::size_t>(r.index_a[m] * nb + r.index_b[m])];
      EXPECT_NEAR(r.weight[m], want, 1e-9 + 1e-4 * want) << na << " x " << nb << " pair " << m;
    }
    const auto best = std::max_element(ref.begin(), ref.end()) - ref.begin();
    EXPECT_EQ(r.best_a * nb + r.best_b, static_cast<int>(best)) << na << " x " << nb;
  }
}

TEST(ContextProduct, SampledMomentsAgreeWithExact) {
  std::mt19937 rng(7);
  const States xa = random_states(60, rng, 0.3), xb = random_states(60, rng, 0.5);
  Eigen::VectorXd wa = Eigen::VectorXd::Constant(60, 1.0), wb = Eigen::VectorXd::Constant(60, 1.0);
  for (int i = 0; i < 60; ++i) wa[i] = 0.2 + (i % 7) * 0.1;
  const PairPotential pot = potential();
  auto moments = [&](bool exact, std::uint64_t seed) {
    ProductOptions opt;
    opt.particles = 2000;
    opt.exact = exact;
    opt.proposals = 20000;
    opt.seed = seed;
    const ProductResult r = pair_product(xa, wa, xb, wb, pot, opt);
    Eigen::Matrix<double, 8, 1> mean = Eigen::Matrix<double, 8, 1>::Zero();
    double wsum = 0;
    for (std::size_t m = 0; m < r.weight.size(); ++m) {
      Eigen::Matrix<double, 8, 1> x;
      x << xa.row(r.index_a[m]).transpose(), xb.row(r.index_b[m]).transpose();
      mean += r.weight[m] * x;
      wsum += r.weight[m];
    }
    return Eigen::Matrix<double, 8, 1>(mean / wsum);
  };
  const auto e = moments(true, 1), s = moments(false, 2);
  // The pair state's mean (R^8) agrees within a third of the particles' spread in each dimension
  // (cu 0.15, cv 0.05, log sizes 0.2).
  const double spread[4] = {0.15, 0.05, 0.2, 0.2};
  for (int d = 0; d < 8; ++d) EXPECT_NEAR(s[d], e[d], spread[d % 4] / 3) << "dimension " << d;
  // The product moves b away from its prior mean: it selects pairs consistent with the learned offset.
  const double prior_gap = xb.col(1).mean() - xa.col(1).mean();
  EXPECT_GT(e[5] - e[1], prior_gap - 0.05);
}

TEST(ContextProduct, DeterministicAndChecked) {
  std::mt19937 rng(11);
  const States xa = random_states(30, rng, 0.3), xb = random_states(30, rng, 0.5);
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(30, 1.0);
  ProductOptions opt;
  opt.particles = 50;
  opt.seed = 9;
  const auto a = pair_product(xa, w, xb, w, potential(), opt), b = pair_product(xa, w, xb, w, potential(), opt);
  EXPECT_EQ(a.index_a, b.index_a);
  EXPECT_EQ(a.index_b, b.index_b);
  EXPECT_EQ(a.index_a.size(), 50u);
  Eigen::VectorXd bad = w;
  bad[3] = std::nan("");
  EXPECT_THROW(pair_product(xa, bad, xb, w, potential(), opt), std::invalid_argument);
  EXPECT_THROW(pair_product(States(0, 4), Eigen::VectorXd(0), xb, w, potential(), opt), std::invalid_argument);
  // All-zero weights: defined output, no NaN.
  const auto z = pair_product(xa, Eigen::VectorXd::Zero(30), xb, w, potential(), opt);
  for (double v : z.weight) EXPECT_TRUE(std::isfinite(v));
  // Context factors are finite and neutral without sources.
  const Eigen::VectorXd f = context_factor(xb, States(0, 4), Eigen::VectorXd(0), potential(), opt);
  EXPECT_TRUE((f.array() == 1.0).all());
}
