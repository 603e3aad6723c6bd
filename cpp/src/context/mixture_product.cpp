#include "holoscene/context/mixture_product.hpp"

// The vote kernels compare floats inside their loops; without trapping math GCC turns the compares into
// blends and vectorises the loops (4x on the message product). No code here relies on FP traps.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-trapping-math")
#endif

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "../core/format.hpp"
#include "vote_kernels.hpp"  // after the pragma: its loops need no-trapping-math to vectorise

namespace holoscene::context {

namespace {

using namespace kernels;

constexpr double kMinBandwidth = 1e-3;

/// splitmix64: small, portable, seedable (same stream on every platform and standard library).
struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed, std::uint64_t stream) : s(seed * 0x9E3779B97F4A7C15ull + stream * 0xD1B54A32D192ED03ull + 1) {}
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return unit(next()); }
  /// A draw as a double in [0, 1).
  static double unit(std::uint64_t z) { return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0); }
  /// A draw as an int in [0, n).
  static int reduce(std::uint64_t z, int n) { return static_cast<int>(z % static_cast<std::uint64_t>(n)); }
};

void check_weights(const Eigen::VectorXd& w, Eigen::Index n, const char* name, const char* states) {
  if (w.size() != n)
    throw std::invalid_argument(std::string(name) + " must have one weight per row of " + states + " (" +
                                std::to_string(n) + "), got " + std::to_string(w.size()));
  for (Eigen::Index i = 0; i < w.size(); ++i)
    if (!(std::isfinite(w[i]) && w[i] >= 0))
      throw std::invalid_argument(std::string(name) + " must be finite and >= 0, got " +
                                  holoscene::detail::format_number(w[i]) + " at " + std::to_string(i));
}

void check_states(const States& x, const char* name) {
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (int d = 0; d < kStateDim; ++d)
      if (!std::isfinite(x(i, d)))
        throw std::invalid_argument(std::string(name) + " must be finite, got " +
                                    holoscene::detail::format_number(x(i, d)) + " at row " + std::to_string(i));
}

void check_options(const ProductOptions& opt) {
  if (opt.particles < 1) throw std::invalid_argument("particles must be >= 1, got " + std::to_string(opt.particles));
  if (opt.votes < 1) throw std::invalid_argument("votes must be >= 1, got " + std::to_string(opt.votes));
  if (opt.proposals < 1) throw std::invalid_argument("proposals must be >= 1, got " + std::to_string(opt.proposals));
  for (int d = 0; d < kStateDim; ++d)
    if (!(std::isfinite(opt.sigma[d]) && opt.sigma[d] >= 0))
      throw std::invalid_argument("sigma must be finite and >= 0, got " + holoscene::detail::format_number(opt.sigma[d]));
}

/// Mass inside [lo, hi] of the kernel density of votes rows [first, first + count) (floored at 1e-6).
double box_mass(const States& v, Eigen::Index first, int count, const Vec4& bw, const Vec4& lo, const Vec4& hi) {
  double mass = 0.0;
  for (Eigen::Index m = first; m < first + count; ++m) {
    double p = 1.0;
    for (int d = 0; d < kStateDim; ++d) {
      const double a = std::isfinite(lo[d]) ? normal_cdf((lo[d] - v(m, d)) / bw[d]) : 0.0;
      const double b = std::isfinite(hi[d]) ? normal_cdf((hi[d] - v(m, d)) / bw[d]) : 1.0;
      p *= std::max(b - a, 0.0);
    }
    mass += p;
  }
  return std::max(count > 0 ? mass / count : 0.0, 1e-6);
}

/// Boxes of states, computed once per product instead of once per pair, per corner (structure of arrays,
/// so the pair loop vectorises over the other side's boxes), with their areas.
struct Boxes {
  std::vector<double> x0, y0, x1, y1, area;
  explicit Boxes(const States& x) {
    const auto n = static_cast<std::size_t>(x.rows());
    x0.resize(n), y0.resize(n), x1.resize(n), y1.resize(n), area.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      const double h = std::exp(x(r, 2)), w = std::exp(x(r, 3));
      x0[i] = x(r, 0) - 0.5 * w;
      y0[i] = x(r, 1) - 0.5 * h;
      x1[i] = x(r, 0) + 0.5 * w;
      y1[i] = x(r, 1) + 0.5 * h;
      area[i] = std::max(x1[i] - x0[i], 0.0) * std::max(y1[i] - y0[i], 0.0);  // as relation_of_boxes has it
    }
  }
  void corners(std::size_t i, double* o) const { o[0] = x0[i], o[1] = y0[i], o[2] = x1[i], o[3] = y1[i]; }
};

std::size_t padded(std::size_t n) { return (n + kTile - 1) / kTile * kTile; }

/// Kernel density of each particle's votes, ready for fast evaluation: votes stored per dimension
/// (structure of arrays, float, padded to a multiple of 8) and pre-scaled by 1 / bandwidth.
struct VoteKernel {
  int k, kp;  // votes, padded count
  Vec4 inv_bw;
  double norm;  // volume / (k prod(sqrt(2 pi) bw))
  std::vector<float> scaled;  // [particle][dim][padded vote]; padding far away (never within the cutoff)

  std::vector<double> inv_mass;  // per particle: 1 / (mass of its kernel density inside the state box)

  VoteKernel(const States& v, int votes_per, const Vec4& bw, double volume, const Vec4& box_lo, const Vec4& box_hi)
      : k(votes_per), kp((votes_per + 7) / 8 * 8) {
    inv_bw = bw.cwiseInverse();
    double p = 1.0;
    for (int d = 0; d < kStateDim; ++d) p *= std::sqrt(2.0 * M_PI) * bw[d];
    norm = volume / (k * p);
    const Eigen::Index n = v.rows() / k;
    scaled.assign(static_cast<std::size_t>(n * kStateDim * kp), 1e18f);
    for (Eigen::Index i = 0; i < n; ++i)
      for (int d = 0; d < kStateDim; ++d) {
        for (int m = 0; m < k; ++m) {
          scaled[static_cast<std::size_t>((i * kStateDim + d) * kp + m)] = static_cast<float>(v(i * k + m, d) * inv_bw[d]);
        }
      }
    // box_mass of every particle: the per-vote products over the dimensions, vectorised over all votes.
    const auto nv = static_cast<std::size_t>(v.rows());
    std::vector<double> column(nv), prob(nv, 1.0);
    for (int d = 0; d < kStateDim; ++d) {
      for (std::size_t m = 0; m < nv; ++m) column[m] = v(static_cast<Eigen::Index>(m), d);
      multiply_box_probability(prob.data(), column.data(), static_cast<int>(nv), box_lo[d], box_hi[d], bw[d]);
    }
    inv_mass.resize(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
      double mass = 0.0;
      for (int m = 0; m < k; ++m) mass += prob[static_cast<std::size_t>(i * k + m)];
      inv_mass[static_cast<std::size_t>(i)] = 1.0 / std::max(mass / k, 1e-6);
    }
  }

  /// Targets pre-scaled for `row`: [dim][target], `stride` = the count rounded up to kTile, the padding far
  /// from every vote.
  std::vector<float> prepare_targets(const States& targets, std::size_t& stride) const {
    stride = padded(static_cast<std::size_t>(targets.rows()));
    std::vector<float> t(kStateDim * stride, 1e18f);
    for (Eigen::Index j = 0; j < targets.rows(); ++j)
      for (int d = 0; d < kStateDim; ++d) t[d * stride + static_cast<std::size_t>(j)] = static_cast<float>(targets(j, d) * inv_bw[d]);
    return t;
  }

  /// LR of every prepared target under particle i's votes: out[t] (`stride` floats).
  void row(Eigen::Index i, const std::vector<float>& t, std::size_t stride, float* out) const {
    const float* v0 = scaled.data() + static_cast<std::size_t>(i * kStateDim) * kp;
    kernel_row(out, t.data(), t.data() + stride, t.data() + 2 * stride, t.data() + 3 * stride,
               static_cast<int>(stride), v0, v0 + kp, v0 + 2 * kp, v0 + 3 * kp, k,
               static_cast<float>(norm * inv_mass[static_cast<std::size_t>(i)]));
  }

  /// The votes again, laid out for `column`: [dim][vote][particle], `stride` particles per row.
  struct Columns {
    std::vector<float> votes, scale;
    std::size_t stride;
  };
  Columns columns() const {
    const std::size_t n = inv_mass.size();
    Columns c{{}, std::vector<float>(padded(n), 0.0f), padded(n)};
    c.votes.assign(static_cast<std::size_t>(kStateDim * k) * c.stride, 1e18f);
    for (std::size_t i = 0; i < n; ++i) {
      c.scale[i] = static_cast<float>(norm * inv_mass[i]);
      for (int d = 0; d < kStateDim; ++d)
        for (int m = 0; m < k; ++m)
          c.votes[static_cast<std::size_t>(d * k + m) * c.stride + i] = scaled[(i * kStateDim + d) * kp + m];
    }
    return c;
  }

  /// LR of the state x under every particle's votes: out[i] (c.stride floats), the same values as `row`.
  void column(const Columns& c, const double* x, float* out) const {
    kernel_column(out, c.votes.data(), static_cast<int>(c.stride), static_cast<int>(c.stride), k, c.scale.data(),
                  static_cast<float>(x[0] * inv_bw[0]), static_cast<float>(x[1] * inv_bw[1]),
                  static_cast<float>(x[2] * inv_bw[2]), static_cast<float>(x[3] * inv_bw[3]));
  }

  /// Likelihood ratio of `x` under particle i's votes.
  /// (No early rejection by the votes' bounding box: the vectorised kernel is cheaper than that branch.)
  double operator()(Eigen::Index i, const double* x) const {
    const float x0 = static_cast<float>(x[0] * inv_bw[0]), x1 = static_cast<float>(x[1] * inv_bw[1]);
    const float x2 = static_cast<float>(x[2] * inv_bw[2]), x3 = static_cast<float>(x[3] * inv_bw[3]);
    const float* v0 = scaled.data() + static_cast<std::size_t>(i * kStateDim) * kp;
    const float *v1 = v0 + kp, *v2 = v1 + kp, *v3 = v2 + kp;
    float s = 0.0f;
    float g[8];
    for (int m0 = 0; m0 < kp; m0 += 8) {
      for (int l = 0; l < 8; ++l) {  // a pure map over 8 votes: vectorises (no reduction, no branches)
        const float a = x0 - v0[m0 + l], b = x1 - v1[m0 + l], c = x2 - v2[m0 + l], e = x3 - v3[m0 + l];
        const float z2 = a * a + b * b + c * c + e * e;
        g[l] = z2 < static_cast<float>(kCutoffZ2) ? fast_exp_neg(-0.5f * z2) : 0.0f;
      }
      for (int l = 0; l < 8; ++l) s += g[l];
    }
    return static_cast<double>(s) * norm * inv_mass[static_cast<std::size_t>(i)];
  }
};

/// Systematic resampling of `n` weights to `count` indices.
std::vector<int> systematic(const std::vector<double>& w, int count, Rng& rng) {
  std::vector<int> out(static_cast<std::size_t>(count));
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  const double step = total / count;
  double u = rng.uniform() * step, c = w.empty() ? 0.0 : w[0];
  std::size_t j = 0;
  for (int m = 0; m < count; ++m) {
    while (c < u && j + 1 < w.size()) c += w[++j];
    out[static_cast<std::size_t>(m)] = static_cast<int>(j);
    u += step;
  }
  return out;
}

/// Index drawn from cumulative weights `cum` (last = total > 0).
int draw(const std::vector<double>& cum, Rng& rng) {
  const double u = rng.uniform() * cum.back();
  return static_cast<int>(std::min<std::size_t>(std::upper_bound(cum.begin(), cum.end(), u) - cum.begin(), cum.size() - 1));
}

}  // namespace

States sample_votes(const States& particles, const Vec4& lo, const Vec4& hi, int votes, std::uint64_t seed) {
  if (votes < 1) throw std::invalid_argument("votes must be >= 1, got " + std::to_string(votes));
  for (int d = 0; d < kStateDim; ++d)
    if (!(std::isfinite(lo[d]) && std::isfinite(hi[d]) && lo[d] <= hi[d]))
      throw std::invalid_argument("offset interval must be finite with lo <= hi, got [" +
                                  holoscene::detail::format_number(lo[d]) + ", " +
                                  holoscene::detail::format_number(hi[d]) + "] in dimension " + std::to_string(d));
  Rng rng(seed, 11);
  const Eigen::Index n = particles.rows();
  States out(n * votes, kStateDim);
  // The stream's draws, all at once (votes - 1 shuffle steps, then votes offsets, per particle and dimension):
  // the values rng.next() would return in that order.
  const int per = 2 * votes - 1;
  std::vector<std::uint64_t> z(static_cast<std::size_t>(n * kStateDim * per));
  splitmix_stream(rng.s, z.data(), z.size());
  std::vector<int> perm(static_cast<std::size_t>(votes));
  const std::uint64_t* next_draw = z.data();
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < kStateDim; ++d) {
      std::iota(perm.begin(), perm.end(), 0);
      for (int m = votes - 1; m > 0; --m) std::swap(perm[m], perm[Rng::reduce(*next_draw++, m + 1)]);
      const double width = (hi[d] - lo[d]) / votes;
      for (int m = 0; m < votes; ++m)
        out(i * votes + m, d) = particles(i, d) + lo[d] + (perm[m] + Rng::unit(*next_draw++)) * width;
    }
  return out;
}

Vec4 vote_bandwidth(const Vec4& sigma, const Vec4& lo, const Vec4& hi, int votes) {
  // Scott's rule for k samples of a uniform in kStateDim dimensions: std (hi - lo) / sqrt(12) times
  // k^(-1 / (d + 4)), so k kernels cover the interval smoothly instead of leaving gaps between them.
  const double scott = std::pow(static_cast<double>(std::max(votes, 1)), -1.0 / (kStateDim + 4));
  Vec4 bw;
  for (int d = 0; d < kStateDim; ++d) {
    const double spread = (hi[d] - lo[d]) / std::sqrt(12.0) * scott;
    bw[d] = std::max(std::sqrt(sigma[d] * sigma[d] + spread * spread), kMinBandwidth);
  }
  return bw;
}

double vote_likelihood_ratio(const States& votes, int first, int count, const double* target, const Vec4& bw,
                             double volume, const Vec4& box_lo, const Vec4& box_hi) {
  double s = 0.0, p = 1.0;
  for (int d = 0; d < kStateDim; ++d) p *= std::sqrt(2.0 * M_PI) * bw[d];
  for (int m = first; m < first + count; ++m) {
    double z2 = 0.0;
    for (int d = 0; d < kStateDim; ++d) {
      const double z = (target[d] - votes(m, d)) / bw[d];
      z2 += z * z;
    }
    if (z2 < kCutoffZ2) s += std::exp(-0.5 * z2);
  }
  return count > 0 ? s * volume / (count * p) / box_mass(votes, first, count, bw, box_lo, box_hi) : 0.0;
}

ProductResult pair_product(const States& xa, const Eigen::VectorXd& wa, const States& xb, const Eigen::VectorXd& wb,
                           const PairPotential& pot, const ProductOptions& opt) {
  check_options(opt);
  if (xa.rows() == 0 || xb.rows() == 0)
    throw std::invalid_argument("pair_product needs particles on both sides, got " + std::to_string(xa.rows()) +
                                " and " + std::to_string(xb.rows()));
  check_states(xa, "xa");
  check_states(xb, "xb");
  check_weights(wa, xa.rows(), "wa", "xa");
  check_weights(wb, xb.rows(), "wb", "xb");
  if (!(pot.outlier >= 0 && pot.outlier <= 1))
    throw std::invalid_argument("outlier must be in [0, 1], got " + holoscene::detail::format_number(pot.outlier));
  if (!(pot.cooccurrence >= 0 && pot.cooccurrence <= 1))
    throw std::invalid_argument("cooccurrence must be in [0, 1], got " + holoscene::detail::format_number(pot.cooccurrence));
  const double phi = pot.cooccurrence, eps = pot.outlier;
  const int k = opt.votes;
  const States va = sample_votes(xa, pot.lo_ab, pot.hi_ab, k, opt.seed * 4 + 1);  // a's votes for b
  const States vb = sample_votes(xb, pot.lo_ba, pot.hi_ba, k, opt.seed * 4 + 2);  // b's votes for a
  const VoteKernel ka(va, k, vote_bandwidth(opt.sigma, pot.lo_ab, pot.hi_ab, k), pot.volume_b, pot.box_lo,
                      pot.box_hi);
  const VoteKernel kb(vb, k, vote_bandwidth(opt.sigma, pot.lo_ba, pot.hi_ba, k), pot.volume_a, pot.box_lo,
                      pot.box_hi);
  const Boxes boxes_a(xa), boxes_b(xb);
  auto psi = [&](int i, int j) {
    const double* a = xa.data() + static_cast<Eigen::Index>(i) * kStateDim;
    const double* b = xb.data() + static_cast<Eigen::Index>(j) * kStateDim;
    double p = ka(i, b);
    if (p > 0) p *= kb(j, a);
    if (p > 0) {
      double ca[4], cb[4];
      boxes_a.corners(static_cast<std::size_t>(i), ca);
      boxes_b.corners(static_cast<std::size_t>(j), cb);
      p *= kNumRelations * pot.relation_ab[static_cast<int>(relation_of_boxes(ca, cb))];
    }
    return phi * ((1.0 - eps) * p + eps) + (1.0 - phi);
  };
  Rng rng(opt.seed, 3);
  std::vector<int> ia, ib;
  std::vector<double> w;
  const long long n_pairs = static_cast<long long>(xa.rows()) * xb.rows();
  if (opt.exact || n_pairs <= opt.particles) {
    // All pairs, row by row of a's particles, each step vectorised over b's: the message a -> b at every
    // b, the message b -> a at a_i from every b, the relations, the weights.
    const Eigen::Index na = xa.rows(), nb = xb.rows();
    std::size_t stride;
    const std::vector<float> targets_b = ka.prepare_targets(xb, stride);
    const VoteKernel::Columns columns_b = kb.columns();
    std::vector<float> la(stride), lb(columns_b.stride);  // LR_{a->b}(xb_j | xa_i), LR_{b->a}(xa_i | xb_j)
    ia.resize(static_cast<std::size_t>(n_pairs));
    ib.resize(static_cast<std::size_t>(n_pairs));
    w.resize(static_cast<std::size_t>(n_pairs));
    double table[kNumRelations];
    for (int r = 0; r < kNumRelations; ++r) table[r] = kNumRelations * pot.relation_ab[static_cast<std::size_t>(r)];
    const bool all_b = (wb.array() > 0).all();  // else pairs with a zero weight are dropped after each row
    std::vector<double> rel(static_cast<std::size_t>(nb));
    std::size_t n = 0;
    for (int i = 0; i < na; ++i) {
      if (wa[i] <= 0) continue;
      double ca[4];
      boxes_a.corners(static_cast<std::size_t>(i), ca);
      relation_row(rel.data(), ca, boxes_a.area[static_cast<std::size_t>(i)], boxes_b.x0.data(), boxes_b.y0.data(),
                   boxes_b.x1.data(), boxes_b.y1.data(), boxes_b.area.data(), static_cast<int>(nb), table);
      ka.row(i, targets_b, stride, la.data());
      kb.column(columns_b, xa.data() + static_cast<Eigen::Index>(i) * kStateDim, lb.data());
      weight_row(w.data() + n, la.data(), lb.data(), rel.data(), wb.data(), static_cast<int>(nb), wa[i], phi, eps);
      std::fill_n(ia.begin() + static_cast<std::ptrdiff_t>(n), nb, i);
      std::size_t kept = n;
      for (int j = 0; j < nb; ++j) {
        if (all_b) {
          ib[kept++] = j;
        } else if (wb[j] > 0) {
          w[kept] = w[n + static_cast<std::size_t>(j)];
          ib[kept++] = j;
        }
      }
      n = kept;
    }
    ia.resize(n);
    ib.resize(n);
    w.resize(n);
  } else {
    std::vector<double> ca(static_cast<std::size_t>(xa.rows())), cb(static_cast<std::size_t>(xb.rows()));
    std::partial_sum(wa.data(), wa.data() + wa.size(), ca.begin());
    std::partial_sum(wb.data(), wb.data() + wb.size(), cb.begin());
    if (ca.back() > 0 && cb.back() > 0) {
      const double scale = ca.back() * cb.back() / opt.proposals;  // keeps weights on the exact product's scale
      for (int m = 0; m < opt.proposals; ++m) {
        const int i = draw(ca, rng), j = draw(cb, rng);
        ia.push_back(i);
        ib.push_back(j);
        w.push_back(scale * psi(i, j));
      }
    }
  }
  ProductResult r;
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  const double norm_ab = wa.sum() * wb.sum();
  r.mass = norm_ab > 0 ? total / norm_ab : 0.0;
  if (w.empty() || !(total > 0)) {
    // Nothing carries weight (all-zero inputs): keep the first pairs, equal weights, so no NaN ever leaves.
    const int n = static_cast<int>(std::min<long long>(n_pairs, opt.particles));
    for (int m = 0; m < n; ++m) {
      r.index_a.push_back(static_cast<int>(m % xa.rows()));
      r.index_b.push_back(static_cast<int>((m / xa.rows()) % xb.rows()));
      r.weight.push_back(1.0 / n);
    }
    r.best_a = r.index_a.front();
    r.best_b = r.index_b.front();
    return r;
  }
  const auto best = static_cast<std::ptrdiff_t>(first_max(w.data(), w.size()));
  r.best_a = ia[static_cast<std::size_t>(best)];
  r.best_b = ib[static_cast<std::size_t>(best)];
  r.best_weight = w[static_cast<std::size_t>(best)] / total;
  if (static_cast<int>(w.size()) <= opt.particles && (opt.exact || n_pairs <= opt.particles)) {
    r.index_a = std::move(ia);
    r.index_b = std::move(ib);
    divide_all(w.data(), w.size(), total);
    r.weight = std::move(w);
    return r;
  }
  const std::vector<int> pick = systematic(w, opt.particles, rng);
  for (int p : pick) {
    r.index_a.push_back(ia[static_cast<std::size_t>(p)]);
    r.index_b.push_back(ib[static_cast<std::size_t>(p)]);
  }
  r.weight.assign(pick.size(), 1.0 / static_cast<double>(pick.size()));
  return r;
}

Eigen::VectorXd context_factor(const States& targets, const States& sources, const Eigen::VectorXd& ws,
                               const PairPotential& pot, const ProductOptions& opt) {
  check_options(opt);
  check_states(targets, "targets");
  check_states(sources, "sources");
  check_weights(ws, sources.rows(), "ws", "sources");
  const double phi = pot.cooccurrence;
  Eigen::VectorXd f = Eigen::VectorXd::Constant(targets.rows(), 1.0);
  const double total = ws.sum();
  if (sources.rows() == 0 || !(total > 0) || targets.rows() == 0) return f;  // no evidence: neutral
  const int k = opt.votes;
  const States vs = sample_votes(sources, pot.lo_ba, pot.hi_ba, k, opt.seed * 4 + 3);  // sources vote for targets
  const VoteKernel kern(vs, k, vote_bandwidth(opt.sigma, pot.lo_ba, pot.hi_ba, k), pot.volume_a, pot.box_lo,
                        pot.box_hi);
  const Boxes boxes_t(targets), boxes_s(sources);
  const VoteKernel::Columns columns = kern.columns();
  std::vector<float> lr(columns.stride);  // LR_{b->a}(target t | votes of source j)
  double table[kNumRelations];
  for (int r = 0; r < kNumRelations; ++r) table[r] = kNumRelations * pot.relation_ab[static_cast<std::size_t>(r)];
  const Eigen::Index nt = targets.rows(), ns = sources.rows();
  std::vector<double> rel(static_cast<std::size_t>(ns)), term(static_cast<std::size_t>(ns));
  for (Eigen::Index t = 0; t < nt; ++t) {
    double ct[4];
    boxes_t.corners(static_cast<std::size_t>(t), ct);
    relation_row(rel.data(), ct, boxes_t.area[static_cast<std::size_t>(t)], boxes_s.x0.data(), boxes_s.y0.data(),
                 boxes_s.x1.data(), boxes_s.y1.data(), boxes_s.area.data(), static_cast<int>(ns), table);
    kern.column(columns, targets.data() + t * kStateDim, lr.data());
    for (Eigen::Index j = 0; j < ns; ++j) term[j] = ws[j] * (static_cast<double>(lr[j]) * rel[j]);
    double s = 0.0;  // summed in source order, as the terms' weights are
    for (Eigen::Index j = 0; j < ns; ++j)
      if (ws[j] > 0) s += term[j];
    f[t] = phi * ((1.0 - pot.outlier) * s / total + pot.outlier) + (1.0 - phi);
  }
  return f;
}

}  // namespace holoscene::context
