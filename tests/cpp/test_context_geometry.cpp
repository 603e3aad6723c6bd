// Tests of the context model's geometry / containment factors and score rule on hand-made models and boxes.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "holoscene/context/geometry.hpp"

using namespace holoscene::context;

namespace {

// Class 0 ("car"): r = log(h / (v_f - v_h)) = log 0.35 exactly (a 0.35-deep box per unit below the horizon),
// ground; class 1 ("sky"): no r distribution; r_any uniform. Containment: class 0 is never inside a car.
GeometryModel model() {
  GeometryModel g;
  g.horizon_mean = 0.5, g.horizon_std = 0.05;
  g.r_any = Eigen::VectorXd::Constant(kRBins + 1, 1.0 / (kRBins + 1));
  Eigen::VectorXd car = Eigen::VectorXd::Constant(kRBins + 1, 1e-3);
  const int peak = static_cast<int>((std::log(0.35) - kRLo) / (kRHi - kRLo) * kRBins);
  car.segment(peak - 2, 5).setConstant(1.0);
  g.r_prob = {car / car.sum(), Eigen::VectorXd()};
  g.ground = {true, false};
  Eigen::VectorXd cont = Eigen::VectorXd::Constant(kContBins, 0.01);
  cont[0] = 0.91;
  g.cont_prob = {cont, Eigen::VectorXd()};
  return g;
}

// A car box with its foot at row vf (normalised) for horizon row vh, in an image of height 100.
Eigen::RowVector4d car_box(double vh, double vf, double x0) {
  const double h = 0.35 * (vf - vh) * 100;
  return {x0, vf * 100 - h, x0 + 1.5 * h, vf * 100};
}

}  // namespace

TEST(ContextGeometry, ContainmentOfHandPlacedBoxes) {
  Boxes b(4, 4);
  b << 0, 0, 100, 100, 10, 10, 50, 50, 50, 0, 150, 100, 300, 300, 310, 310;
  const Eigen::VectorXd c = containment(b);
  EXPECT_DOUBLE_EQ(c[0], 0.5);
  EXPECT_DOUBLE_EQ(c[1], 1.0);
  EXPECT_DOUBLE_EQ(c[2], 0.5);
  EXPECT_DOUBLE_EQ(c[3], 0.0);
  const Eigen::VectorXd r = containment(b, {1, 2, 0, 3});  // box 0 counts only inside the better box 2
  EXPECT_DOUBLE_EQ(r[0], 0.5);
  EXPECT_DOUBLE_EQ(r[1], 1.0);
  EXPECT_DOUBLE_EQ(r[2], 0.0);
  EXPECT_THROW(containment(b, {0, 1}), std::invalid_argument);
}

TEST(ContextGeometry, HorizonAndHeightFactors) {
  const GeometryModel g = model();
  const double vh = 0.54;  // the scene's horizon: within the prior, not at its mean
  Boxes b(5, 4);
  b.row(0) = car_box(vh, 0.7, 0);
  b.row(1) = car_box(vh, 0.85, 100);
  b.row(2) = car_box(vh, 0.95, 200);
  const Eigen::RowVector4d tall = car_box(vh, 0.8, 300);
  b.row(3) << tall[0], tall[3] - 2 * (tall[3] - tall[1]), tall[2], tall[3];  // twice as tall as its foot allows
  b.row(4) << 0, 0, 100, 30;                                                 // sky: no factor
  const Eigen::VectorXd s = Eigen::VectorXd::Constant(5, 0.9);
  const GeometryFactors f = geometry_factors(g, b, {0, 0, 0, 0, 1}, s, 100.0, 0.2);
  EXPECT_NEAR(f.horizon, vh, 0.01);
  for (int i = 0; i < 3; ++i) EXPECT_GT(f.geometry[i], 5.0) << i;  // a consistent car: about p_car / p_any
  EXPECT_LT(f.geometry[3], 0.3);                                     // about eps
  EXPECT_DOUBLE_EQ(f.geometry[4], 1.0);
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(f.containment[i], 1.0);  // no car inside another
  // Nothing detected: the prior's mean; a wrong class index or size: no factor or an error.
  EXPECT_DOUBLE_EQ(geometry_factors(g, Boxes(0, 4), {}, Eigen::VectorXd(0), 100.0, 0.2).horizon, 0.5);
  EXPECT_DOUBLE_EQ(geometry_factors(g, b.topRows(1), {7}, s.head(1), 100.0, 0.2).geometry[0], 1.0);
  EXPECT_THROW(geometry_factors(g, b, {0}, s, 100.0, 0.2), std::invalid_argument);
  EXPECT_THROW(geometry_factors(g, b.topRows(1), {0}, s.head(1), 0.0, 0.2), std::invalid_argument);
  EXPECT_THROW(geometry_factors(g, b.topRows(1), {0}, s.head(1), INFINITY, 0.2), std::invalid_argument);
  // A NaN or inverted box is an error, not a factor of 1.
  Boxes bad = b.topRows(2);
  bad(1, 2) = NAN;
  EXPECT_THROW(geometry_factors(g, bad, {0, 0}, s.head(2), 100.0, 0.2), std::invalid_argument);
  EXPECT_THROW(containment(bad, {}), std::invalid_argument);
  bad(1, 2) = bad(1, 0) - 1;
  EXPECT_THROW(geometry_factors(g, bad, {0, 0}, s.head(2), 100.0, 0.2), std::invalid_argument);
}

TEST(ContextGeometry, AFragmentInsideABetterCarIsDownWeighted) {
  const GeometryModel g = model();
  Boxes b(3, 4);
  b << 0, 50, 60, 90, 10, 50, 40, 90, 200, 50, 260, 90;  // box 1 lies inside box 0
  Eigen::VectorXd s(3);
  s << 0.8, 0.7, 0.6;
  const GeometryFactors f = geometry_factors(g, b, {0, 0, 0}, s, 100.0, 0.2);
  EXPECT_DOUBLE_EQ(f.containment[0], 1.0);
  EXPECT_NEAR(f.containment[1], 0.8 * 0.01 / 0.91 + 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(f.containment[2], 1.0);
  s << 0.6, 0.7, 0.6;  // now the small box scores higher: it is not inside a better one, half the big one is
  const GeometryFactors h = geometry_factors(g, b, {0, 0, 0}, s, 100.0, 0.2);
  EXPECT_NEAR(h.containment[0], 0.8 * 0.01 / 0.91 + 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(h.containment[1], 1.0);
}

TEST(ContextGeometry, ScoreRule) {
  const ScoreModel bayes;
  const Rescored r = rescore(0.5, 4.0, 1.0, 1.0, bayes, 0.5);  // odds 1 x 4^0.5
  EXPECT_DOUBLE_EQ(r.ratio, 2.0);
  EXPECT_DOUBLE_EQ(r.score, 2.0 / 3.0);
  const Rescored f = rescore(0.5, 1.0, 4.0, 0.25, bayes, 0.5);  // the factors cancel
  EXPECT_NEAR(f.ratio, 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(rescore(0.3, std::nan(""), 1.0, 1.0, bayes, 0.5).score, 0.3);  // NaN ratio reads as 1
  EXPECT_GT(rescore(0.3, INFINITY, 1.0, 1.0, bayes, 1.0).score, 0.999);
  const ScoreModel cal{true, 0.1, 0.9, 0.5, 0.2, 0.3};
  const Rescored c = rescore(0.4, 2.0, 3.0, 0.5, cal, 0.5);
  const double log_f = 0.5 * std::log(2.0) + 0.2 * std::log(3.0) + 0.3 * std::log(0.5);
  EXPECT_NEAR(c.ratio, std::exp(log_f), 1e-12);
  EXPECT_NEAR(c.score, 1.0 / (1.0 + std::exp(-(0.1 + 0.9 * std::log(0.4 / 0.6) + log_f))), 1e-12);
  EXPECT_FALSE(std::isnan(rescore(std::nan(""), 2.0, 1.0, 1.0, bayes, 0.5).score));
}

TEST(ContextGeometry, ModelCheck) {
  GeometryModel g = model();
  EXPECT_NO_THROW(g.check());
  g.horizon_std = 0.0;
  EXPECT_THROW(g.check(), std::invalid_argument);
  g = model();
  g.r_prob[0][3] = 0.0;
  EXPECT_THROW(g.check(), std::invalid_argument);
  g = model();
  g.ground.pop_back();
  EXPECT_THROW(g.check(), std::invalid_argument);
}
