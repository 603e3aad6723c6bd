#include "holoscene/registration/icp2d.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <limits>
#include <cmath>
#include <stdexcept>
#include <string>

#include "../core/format.hpp"
#include "../core/parallel.hpp"

namespace holoscene::registration {

namespace {

using holoscene::detail::format_number;

/// Smallest-eigenvalue eigenvector of a symmetric 2x2 matrix [a b; b c] and the eigenvalues (lmin, lmax).
void eig2(double a, double b, double c, Eigen::Vector2d* vmin, double* lmin, double* lmax) {
  const double tr = a + c, det = a * c - b * b;
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4.0 - det));
  *lmin = tr / 2.0 - disc;
  *lmax = tr / 2.0 + disc;
  // (A - lmax I) v = 0 gives the eigenvector of lmax; the normal is orthogonal to it.
  Eigen::Vector2d vmax;
  if (std::abs(b) > 1e-300) {
    vmax = Eigen::Vector2d(b, *lmax - a);
  } else {
    vmax = a >= c ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1);
  }
  const double n = vmax.norm();
  vmax = n > 0 ? Eigen::Vector2d(vmax / n) : Eigen::Vector2d(1, 0);
  *vmin = Eigen::Vector2d(-vmax.y(), vmax.x());
}

struct Pair {
  double d2;
  std::uint32_t src;
  std::uint32_t tgt;
};

/// Gated nearest-neighbour correspondences of the transformed source, then trimmed to the best fraction.
/// `nn` keeps each source point's raw nearest neighbour between calls (-1: none): its distance at the new pose
/// bounds the search (warm start); OrderedNearest2D mostly proves the nearest point without a grid search.
/// (Skipping the search when a point moved less than half the gap to its second-nearest neighbour, exact by the
/// triangle inequality, skipped ~54 % of the searches on the Malaga log but made icp2d ~35 % slower: the wider
/// search radius that the gap needs costs more than the skips save.)
void correspondences(const std::vector<double>& moved, const ICP2DTarget& target, bool need_normals,
                     double max_d2, double trim, std::vector<Pair>* pairs, std::vector<std::int64_t>* nn_rows,
                     std::vector<double>* nn_d2, std::vector<double>* clearance) {
  const int n = static_cast<int>(moved.size() / 2);
  if (nn_rows->size() != static_cast<std::size_t>(n)) nn_rows->assign(n, -1);
  nn_d2->resize(n);
  std::vector<std::int64_t>& nn = *nn_rows;
  const NearestGrid2D& grid = target.grid();
  auto body = [&](int i) {
    const double qx = moved[2 * i], qy = moved[2 * i + 1];
    const std::int64_t prev = nn[i];
    double bound = max_d2, d2p = std::numeric_limits<double>::infinity();
    if (prev >= 0) {
      d2p = (target.point(static_cast<std::size_t>(prev)) - Eigen::Vector2d(qx, qy)).squaredNorm();
      if (d2p < bound) bound = d2p;
    }
    double d2;
    std::int64_t j = grid.nearest(qx, qy, bound, &d2);
    if (j < 0 && prev >= 0 && d2p < max_d2) {
      j = prev;  // nothing strictly closer than the previous match: it is still the nearest
      d2 = d2p;
    }
    nn[i] = j >= 0 ? j : prev;
    (*nn_d2)[i] = j >= 0 ? d2 : std::numeric_limits<double>::infinity();
  };
  if (n >= 4096) {
    holoscene::detail::parallel_for(0, n, body, 256);
  } else {
    if (clearance->empty()) *clearance = target.clearance();  // known with the normals (else computed on demand)
    OrderedNearest2D search(target.data(), target.size(), grid, max_d2, clearance);
    search.update(moved.data(), static_cast<std::size_t>(n), nn.data(), nn_d2->data());
  }
  pairs->clear();
  for (int i = 0; i < n; ++i) {
    const std::int64_t j = nn[i];
    if (j < 0 || !((*nn_d2)[i] < max_d2)) continue;
    if (need_normals && !target.normal_valid(static_cast<std::size_t>(j))) continue;
    pairs->push_back(Pair{(*nn_d2)[i], static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j)});
  }
  if (trim < 1.0 && !pairs->empty()) {
    const std::size_t keep = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(trim * pairs->size())));
    if (keep < pairs->size()) {
      std::nth_element(pairs->begin(), pairs->begin() + keep, pairs->end(),
                       [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
      pairs->resize(keep);
    }
  }
}

void transform(const double* xy, std::size_t n, const Eigen::Matrix3d& T, std::vector<double>* out) {
  out->resize(2 * n);
  const double r00 = T(0, 0), r01 = T(0, 1), r10 = T(1, 0), r11 = T(1, 1), tx = T(0, 2), ty = T(1, 2);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = xy[2 * i], y = xy[2 * i + 1];
    (*out)[2 * i] = r00 * x + r01 * y + tx;
    (*out)[2 * i + 1] = r10 * x + r11 * y + ty;
  }
}

/// Re-orthonormalise the rotation block (keeps T exactly rigid after many compositions).
void normalise(Eigen::Matrix3d* T) {
  const double th = std::atan2((*T)(1, 0), (*T)(0, 0));
  const double c = std::cos(th), s = std::sin(th);
  (*T)(0, 0) = c;
  (*T)(0, 1) = -s;
  (*T)(1, 0) = s;
  (*T)(1, 1) = c;
  (*T)(2, 0) = 0;
  (*T)(2, 1) = 0;
  (*T)(2, 2) = 1;
}

}  // namespace

Eigen::Matrix3d se2(double x, double y, double theta) {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  const double c = std::cos(theta), s = std::sin(theta);
  T(0, 0) = c;
  T(0, 1) = -s;
  T(1, 0) = s;
  T(1, 1) = c;
  T(0, 2) = x;
  T(1, 2) = y;
  return T;
}

void check_se2(const Eigen::Matrix3d& T, const char* name, double tol) {
  if (!T.allFinite()) throw std::invalid_argument(std::string(name) + " must be finite, got NaN/inf entries");
  const Eigen::Matrix2d R = T.topLeftCorner<2, 2>();
  const double orth = (R.transpose() * R - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  const double last = std::max({std::abs(T(2, 0)), std::abs(T(2, 1)), std::abs(T(2, 2) - 1.0)});
  if (orth > tol || std::abs(det - 1.0) > tol || last > tol) {
    throw std::invalid_argument(std::string(name) +
                                " must be a rigid SE(2) transform (orthonormal rotation with det +1, last row 0 0 1), "
                                "got R^T R - I max " + format_number(orth) + ", det " + format_number(det) +
                                ", last row [" + format_number(T(2, 0)) + " " + format_number(T(2, 1)) + " " +
                                format_number(T(2, 2)) + "]");
  }
}

namespace {
const double* checked_target(const double* xy, std::size_t n) {
  if (n == 0) throw std::invalid_argument("target must not be empty");
  for (std::size_t i = 0; i < 2 * n; ++i)
    if (!std::isfinite(xy[i]))
      throw std::invalid_argument("target must be finite, got a non-finite coordinate at row " + std::to_string(i / 2));
  return xy;
}
}  // namespace

void ICP2DConfig::validate() const {
  const ICP2DConfig& c = *this;
  if (!(c.max_correspondence_distance > 0.0) || !std::isfinite(c.max_correspondence_distance))
    throw std::invalid_argument("max_correspondence_distance must be a positive finite number, got " +
                                format_number(c.max_correspondence_distance));
  if (!(c.trim_fraction > 0.0 && c.trim_fraction <= 1.0))
    throw std::invalid_argument("trim_fraction must be in (0, 1], got " + format_number(c.trim_fraction));
  if (c.max_iterations < 1)
    throw std::invalid_argument("max_iterations must be >= 1, got " + std::to_string(c.max_iterations));
  if (!(c.tolerance_translation > 0.0) || !(c.tolerance_rotation > 0.0))
    throw std::invalid_argument("tolerance_translation and tolerance_rotation must be > 0, got " +
                                format_number(c.tolerance_translation) + " and " + format_number(c.tolerance_rotation));
  if (!(c.min_inlier_ratio >= 0.0 && c.min_inlier_ratio <= 1.0))
    throw std::invalid_argument("min_inlier_ratio must be in [0, 1], got " + format_number(c.min_inlier_ratio));
  if (c.min_inliers < 0) throw std::invalid_argument("min_inliers must be >= 0, got " + std::to_string(c.min_inliers));
  if (std::isnan(c.max_rmse)) throw std::invalid_argument("max_rmse must not be NaN");
  if (!(c.min_degeneracy >= 0.0 && c.min_degeneracy <= 1.0))
    throw std::invalid_argument("min_degeneracy must be in [0, 1], got " + format_number(c.min_degeneracy));
}

ICP2DTarget::ICP2DTarget(const double* xy, std::size_t n, int normal_neighbors)
    : points_(checked_target(xy, n), xy + 2 * n), grid_(xy, n) {
  if (normal_neighbors < 0 || normal_neighbors == 1 || normal_neighbors == 2 || normal_neighbors > 64)
    throw std::invalid_argument("normal_neighbors must be 0 (no normals) or in 3..64, got " +
                                std::to_string(normal_neighbors));
  if (normal_neighbors == 0) return;
  normals_.assign(2 * n, 0.0);
  normal_ok_.assign(n, 0);
  clearance_.assign(n, 0.0);
  const int k = normal_neighbors;
  // The k-th distance of the previous point starts the next one's search (neighbouring rows, similar density).
  auto body = [&](int i, double* kth_d2) {
    std::int64_t idx[65];
    double d2[65];
    const int found = knn_for_normal(i, k, 2.0 * *kth_d2, idx, d2);
    *kth_d2 = found > 0 ? d2[found - 1] : 0.0;
    // OrderedNearest2D's clearance of row i (distance to all rows but i - 1, i, i + 1) is the first such row in
    // the sorted list; if the list holds none, the k-th distance bounds it from below.
    double h = found > 0 ? d2[found - 1] : 0.0;
    for (int j = 0; j < found; ++j)
      if (idx[j] < i - 1 || idx[j] > i + 1) {
        h = d2[j];
        break;
      }
    clearance_[i] = h;
    if (found < 3) return;
    double mx = 0, my = 0;
    for (int j = 0; j < found; ++j) {
      mx += xy[2 * idx[j]];
      my += xy[2 * idx[j] + 1];
    }
    mx /= found;
    my /= found;
    double a = 0, b = 0, c = 0;
    for (int j = 0; j < found; ++j) {
      const double dx = xy[2 * idx[j]] - mx, dy = xy[2 * idx[j] + 1] - my;
      a += dx * dx;
      b += dx * dy;
      c += dy * dy;
    }
    Eigen::Vector2d nrm;
    double lmin, lmax;
    eig2(a, b, c, &nrm, &lmin, &lmax);
    normals_[2 * i] = nrm.x();
    normals_[2 * i + 1] = nrm.y();
    // Usable when the neighbourhood is elongated (a line), not a blob.
    normal_ok_[i] = (lmax > 0.0 && lmin <= 0.25 * lmax) ? 1 : 0;
  };
  if (n >= 16384) {
    holoscene::detail::parallel_for(0, static_cast<int>(n), [&](int i) {
      double kth = 0.0;
      body(i, &kth);
    }, 1024);
  } else {
    double kth = 0.0;
    for (int i = 0; i < static_cast<int>(n); ++i) body(i, &kth);
  }
}

int ICP2DTarget::knn_for_normal(int i, int k, double start_d2, std::int64_t* idx, double* d2) const {
  // The kd-tree's answer, usually found on the grid: search within a bound that grows until it holds k points
  // (then it holds the k nearest). Without equal distances the k nearest points and their order are unique, so
  // both give the same list and the same normal; with a tie at or inside the k-th place the tree decides (its
  // traversal order breaks ties). A point beyond the bound is strictly farther than the k-th.
  const double qx = points_[2 * i], qy = points_[2 * i + 1];
  if (size() > static_cast<std::size_t>(k)) {
    double bound = start_d2 > 0 && std::isfinite(start_d2) ? start_d2 : grid_.cell_size() * grid_.cell_size();
    for (int tries = 0; tries < 128; ++tries, bound *= 2.0) {
      const int found = grid_.nearest_k(qx, qy, bound, k + 1, idx, d2);
      if (found < k) continue;
      bool tie = false;
      for (int j = 0; j + 1 < found && !tie; ++j) tie = d2[j] == d2[j + 1];
      if (!tie) return k;
      break;
    }
  }
  return tree().knn(Eigen::Vector2d(qx, qy), k, idx, d2);
}

const KdTree2D& ICP2DTarget::tree() const {
  std::call_once(tree_->once, [this] { tree_->tree = std::make_unique<KdTree2D>(points_.data(), size()); });
  return *tree_->tree;
}

ICP2DResult icp2d(const double* source_xy, std::size_t n, const ICP2DTarget& target, const Eigen::Matrix3d& T_init,
                  const ICP2DConfig& config) {
  config.validate();
  check_se2(T_init, "T_init");
  if (n == 0) throw std::invalid_argument("source must not be empty");
  for (std::size_t i = 0; i < 2 * n; ++i)
    if (!std::isfinite(source_xy[i]))
      throw std::invalid_argument("source must be finite, got a non-finite coordinate at row " + std::to_string(i / 2));
  const bool p2l = config.method == ICPMethod::PointToLine;
  if (p2l && !target.has_normals())
    throw std::invalid_argument("point_to_line needs a target with normals (normal_neighbors >= 3)");

  const double max_d2 = config.max_correspondence_distance * config.max_correspondence_distance;
  const double max_rmse = config.max_rmse < 0 ? 0.4 * config.max_correspondence_distance : config.max_rmse;
  const std::size_t min_pairs = p2l ? 3 : 2;

  ICP2DResult res;
  Eigen::Matrix3d T = T_init;
  normalise(&T);
  std::vector<double> moved;
  std::vector<Pair> pairs;
  std::vector<std::int64_t> sj;
  std::vector<double> sd2, clearance;  // clearance: OrderedNearest2D cache
  bool small_update = false;
  std::string fail;
  Eigen::Matrix3d T_last = T, T_before_last = T;  // poses before the last two updates (limit-cycle check)

  for (int it = 1; it <= config.max_iterations; ++it) {
    transform(source_xy, n, T, &moved);
    correspondences(moved, target, p2l, max_d2, config.trim_fraction, &pairs, &sj, &sd2, &clearance);
    if (pairs.size() < min_pairs) {
      fail = "too few correspondences within max_correspondence_distance (" + std::to_string(pairs.size()) + ")";
      break;
    }
    double cx = 0, cy = 0;  // matched source centroid (the increment is solved about it, for conditioning)
    double dx, dy, dth;
    const double inv_n = 1.0 / static_cast<double>(pairs.size());
    if (!p2l) {
      // One pass of sums relative to a reference point near the data (no cancellation), then the centred
      // cross-covariance: S = sum p q^T - N p_mean q_mean^T.
      const double rx = moved[2 * pairs[0].src], ry = moved[2 * pairs[0].src + 1];
      double spx = 0, spy = 0, sqx = 0, sqy = 0, sxx = 0, sxy = 0, syx = 0, syy = 0;
      for (const Pair& p : pairs) {
        const double px = moved[2 * p.src] - rx, py = moved[2 * p.src + 1] - ry;
        const Eigen::Vector2d q = target.point(p.tgt);
        const double qx = q.x() - rx, qy = q.y() - ry;
        spx += px;
        spy += py;
        sqx += qx;
        sqy += qy;
        sxx += px * qx;
        sxy += px * qy;
        syx += py * qx;
        syy += py * qy;
      }
      const double mpx = spx * inv_n, mpy = spy * inv_n, mqx = sqx * inv_n, mqy = sqy * inv_n;
      const double n_ = static_cast<double>(pairs.size());
      const double sc = (sxx - n_ * mpx * mqx) + (syy - n_ * mpy * mqy);  // sum p.q (centred)
      const double ss = (sxy - n_ * mpx * mqy) - (syx - n_ * mpy * mqx);  // sum p x q (centred)
      dth = std::atan2(ss, sc);
      cx = rx + mpx;
      cy = ry + mpy;
      // p'' = R (p' - c) + q_mean  =>  in the centred frame: translation q_mean - c
      dx = mqx - mpx;
      dy = mqy - mpy;
    } else {
      for (const Pair& p : pairs) {
        cx += moved[2 * p.src];
        cy += moved[2 * p.src + 1];
      }
      cx *= inv_n;
      cy *= inv_n;
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (const Pair& p : pairs) {
        const double px = moved[2 * p.src] - cx, py = moved[2 * p.src + 1] - cy;
        const Eigen::Vector2d q = target.point(p.tgt);
        const Eigen::Vector2d nq = target.normal(p.tgt);
        const double r = nq.x() * (moved[2 * p.src] - q.x()) + nq.y() * (moved[2 * p.src + 1] - q.y());
        const Eigen::Vector3d J(nq.x(), nq.y(), nq.x() * -py + nq.y() * px);
        H.noalias() += J * J.transpose();
        g.noalias() += J * r;
      }
      H.diagonal().array() += 1e-9 * H.trace() + 1e-12;
      const Eigen::Vector3d delta = -H.ldlt().solve(g);
      if (!delta.allFinite()) {
        fail = "singular normal equations";
        break;
      }
      dx = delta.x();
      dy = delta.y();
      dth = delta.z();
      // Trust region: a Gauss-Newton step longer than the correspondence gate (or a large turn) comes from a
      // nearly singular system (e.g. sliding along a wall); shorten it instead of jumping away.
      const double step = std::hypot(dx, dy);
      const double scale = std::min({1.0, config.max_correspondence_distance / std::max(step, 1e-300),
                                     0.5 / std::max(std::abs(dth), 1e-300)});
      dx *= scale;
      dy *= scale;
      dth *= scale;
    }
    // Increment in the centred frame: p'' = R(dth) (p' - c) + c + d  => world increment.
    const Eigen::Matrix3d D = se2(cx, cy, 0) * se2(dx, dy, dth) * se2(-cx, -cy, 0);
    T_before_last = T_last;
    T_last = T;
    T = D * T;
    normalise(&T);
    res.iterations = it;
    // Translation of the increment measured at the centroid (independent of the world origin).
    const double step_t_c = std::hypot(dx, dy);
    if (step_t_c < config.tolerance_translation && std::abs(dth) < config.tolerance_rotation) {
      small_update = true;
      break;
    }
    // Limit cycle: the correspondence set flips between two states (typically through trimming) and the pose
    // returns to where it was two iterations ago. If the cycle is small (<= 100 tolerances) the estimate is
    // settled to within the cycle: stop there; a larger cycle runs on and ends as "did not converge".
    if (it >= 2) {
      // B = T_before_last^-1 T without a general inverse: R_b^T (t - t_b), angle difference.
      const Eigen::Matrix2d Rb = T_before_last.topLeftCorner<2, 2>();
      const Eigen::Vector2d bt = Rb.transpose() * (T.topRightCorner<2, 1>() - T_before_last.topRightCorner<2, 1>());
      const Eigen::Matrix2d BR = Rb.transpose() * T.topLeftCorner<2, 2>();
      const bool back = bt.norm() < config.tolerance_translation &&
                        std::abs(std::atan2(BR(1, 0), BR(0, 0))) < config.tolerance_rotation;
      if (back && step_t_c <= 100.0 * config.tolerance_translation &&
          std::abs(dth) <= 100.0 * config.tolerance_rotation) {
        small_update = true;
        break;
      }
    }
  }

  res.T_target_source = T;
  // Final statistics at the returned pose (not at the previous iterate). After a converged (tiny) update the
  // last pairs are re-measured at the final pose and re-gated; otherwise a fresh correspondence search is done.
  transform(source_xy, n, T, &moved);
  if (small_update) {
    std::size_t w = 0;
    for (const Pair& p : pairs) {
      const Eigen::Vector2d q = target.point(p.tgt);
      const double ex = moved[2 * p.src] - q.x(), ey = moved[2 * p.src + 1] - q.y();
      const double d2 = ex * ex + ey * ey;
      if (d2 < max_d2) pairs[w++] = Pair{d2, p.src, p.tgt};
    }
    pairs.resize(w);
  } else {
    correspondences(moved, target, p2l, max_d2, config.trim_fraction, &pairs, &sj, &sd2, &clearance);
  }
  res.num_inliers = static_cast<int>(pairs.size());
  res.inlier_ratio = static_cast<double>(pairs.size()) / static_cast<double>(n);
  double sse = 0;
  if (!pairs.empty()) {
    double cx = 0, cy = 0;
    for (const Pair& p : pairs) {
      cx += moved[2 * p.src];
      cy += moved[2 * p.src + 1];
    }
    cx /= pairs.size();
    cy /= pairs.size();
    double rr = 0;
    for (const Pair& p : pairs) {
      const double px = moved[2 * p.src] - cx, py = moved[2 * p.src + 1] - cy;
      rr += px * px + py * py;
    }
    const double L = std::sqrt(std::max(rr / pairs.size(), 1e-12));
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (const Pair& p : pairs) {
      const double px = moved[2 * p.src] - cx, py = moved[2 * p.src + 1] - cy;
      const Eigen::Vector2d q = target.point(p.tgt);
      if (p2l) {
        const Eigen::Vector2d nq = target.normal(p.tgt);
        const double r = nq.x() * (moved[2 * p.src] - q.x()) + nq.y() * (moved[2 * p.src + 1] - q.y());
        sse += r * r;
      } else {
        sse += p.d2;
      }
      if (target.has_normals() && target.normal_valid(p.tgt)) {
        const Eigen::Vector2d nq = target.normal(p.tgt);
        const Eigen::Vector3d J(nq.x(), nq.y(), (nq.x() * -py + nq.y() * px) / L);
        H.noalias() += J * J.transpose();
      }
    }
    res.rmse = std::sqrt(sse / pairs.size());
    if (target.has_normals() && H.trace() > 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(H);
      const Eigen::Vector3d ev = es.eigenvalues();
      res.degeneracy = ev.maxCoeff() > 0 ? std::max(0.0, ev.minCoeff()) / ev.maxCoeff() : 0.0;
    } else {
      res.degeneracy = 1.0;  // not measurable without normals (point-to-point on a bare target)
    }
  } else {
    res.rmse = std::numeric_limits<double>::infinity();
    res.degeneracy = 0.0;
  }

  const std::size_t need = std::max<std::size_t>(static_cast<std::size_t>(config.min_inliers), min_pairs);
  // Structural reasons first (they explain a failure to settle), then convergence, then the fit quality.
  if (!fail.empty()) {
    res.status = fail;
  } else if (static_cast<std::size_t>(res.num_inliers) < need) {
    res.status = "too few inliers (" + std::to_string(res.num_inliers) + " < " + std::to_string(need) + ")";
  } else if (res.inlier_ratio < config.min_inlier_ratio) {
    res.status = "inlier ratio " + format_number(res.inlier_ratio) + " below min_inlier_ratio " + format_number(config.min_inlier_ratio);
  } else if (p2l && config.min_degeneracy > 0 && res.degeneracy < config.min_degeneracy) {
    res.status = "degenerate geometry (eigenvalue ratio " + format_number(res.degeneracy) + " < min_degeneracy " +
                 format_number(config.min_degeneracy) + ")";
  } else if (!small_update) {
    res.status = "did not converge in " + std::to_string(config.max_iterations) + " iterations";
  } else if (!(res.rmse <= max_rmse)) {
    res.status = "rmse " + format_number(res.rmse) + " above max_rmse " + format_number(max_rmse);
  } else {
    res.status = "converged";
    res.converged = true;
  }
  return res;
}

ICP2DResult icp2d(const std::vector<Eigen::Vector2d>& source, const std::vector<Eigen::Vector2d>& target,
                  const Eigen::Matrix3d& T_init, const ICP2DConfig& config) {
  std::vector<double> s(2 * source.size()), t(2 * target.size());
  for (std::size_t i = 0; i < source.size(); ++i) {
    s[2 * i] = source[i].x();
    s[2 * i + 1] = source[i].y();
  }
  for (std::size_t i = 0; i < target.size(); ++i) {
    t[2 * i] = target[i].x();
    t[2 * i + 1] = target[i].y();
  }
  if (target.empty()) throw std::invalid_argument("target must not be empty");
  ICP2DTarget tgt(t.data(), target.size(), config.method == ICPMethod::PointToLine ? 8 : 0);
  return icp2d(s.data(), source.size(), tgt, T_init, config);
}

}  // namespace holoscene::registration
