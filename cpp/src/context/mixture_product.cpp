#include "holoscene/context/mixture_product.hpp"

// The vote kernels compare floats inside their loops; without trapping math GCC turns the compares into
// blends and vectorises the loops (4x on the message product). No code here relies on FP traps.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-trapping-math")
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <string>

#include "../core/format.hpp"

namespace holoscene::context {

namespace {

constexpr double kMinBandwidth = 1e-3;
constexpr double kCutoffZ2 = 36.0;  // kernel terms beyond 6 sigma are below 1e-7 of the peak: skipped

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
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  int below(int n) { return static_cast<int>(next() % static_cast<std::uint64_t>(n)); }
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

/// exp(x) for x <= 0 in float to ~2e-7 relative (2^n by the exponent bits times a degree-6 Taylor series
/// of e^f, |f| <= ln2 / 2), branch-free so the vote loop vectorises; std::exp dominated the product's time.
inline float fast_exp_neg(float x) {
  x = x < -80.0f ? -80.0f : x;
  const float t = x * 1.44269504f;                          // log2(e)
  const float r = (t - 0.5f) + 12582912.0f;                 // 1.5 * 2^23: the mantissa rounds t to an integer
  std::int32_t ri;
  std::memcpy(&ri, &r, sizeof ri);
  const std::int32_t n = ri - 0x4B400000;
  const float f = (t - (r - 12582912.0f)) * 0.693147181f;
  const float p = 1.0f + f * (1.0f + f * (0.5f + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720))))));
  const std::int32_t bits = (n + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

/// Standard normal CDF to 1.5e-7 (Abramowitz & Stegun 7.1.26 for erf): std::erfc made up most of the
/// cost of a sampled product (it runs for every vote and dimension).
inline double normal_cdf(double z) {
  const double x = std::fabs(z) * M_SQRT1_2;
  const double t = 1.0 / (1.0 + 0.3275911 * x);
  const double poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
  const double half_erfc = 0.5 * poly * std::exp(-x * x);  // 0.5 erfc(|z| / sqrt 2)
  return z >= 0 ? 1.0 - half_erfc : half_erfc;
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

// The kernels' hot loop, compiled twice on x86-64 GCC (AVX2 and the baseline) and picked at load time, so
// the portable build still uses 8-wide vectors where the CPU has them.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__)
#define HOLOSCENE_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HOLOSCENE_CLONES
#endif

/// acc[t] += exp(-|target_t - vote|^2 / 2) for the targets within the cutoff (coordinates pre-scaled).
HOLOSCENE_CLONES void accumulate_votes(float* __restrict acc, const float* __restrict p0, const float* __restrict p1,
                                       const float* __restrict p2, const float* __restrict p3, int n, float a0,
                                       float a1, float a2, float a3) {
  for (int t = 0; t < n; ++t) {  // a map over the targets: vectorises
    const float a = p0[t] - a0, b = p1[t] - a1, c = p2[t] - a2, e = p3[t] - a3;
    const float z2 = a * a + b * b + c * c + e * e;
    acc[t] += z2 < static_cast<float>(kCutoffZ2) ? fast_exp_neg(-0.5f * z2) : 0.0f;
  }
}

/// Boxes [x0, y0, x1, y1] of states, computed once per product instead of once per pair.
std::vector<double> state_boxes(const States& x) {
  std::vector<double> b(static_cast<std::size_t>(x.rows()) * 4);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const double h = std::exp(x(i, 2)), w = std::exp(x(i, 3));
    double* o = b.data() + 4 * i;
    o[0] = x(i, 0) - 0.5 * w;
    o[1] = x(i, 1) - 0.5 * h;
    o[2] = x(i, 0) + 0.5 * w;
    o[3] = x(i, 1) + 0.5 * h;
  }
  return b;
}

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
    inv_mass.resize(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) inv_mass[static_cast<std::size_t>(i)] = 1.0 / box_mass(v, i * k, k, bw, box_lo, box_hi);
  }

  /// LR of every target under every particle's votes: out[i * n_targets + t], vectorised over the targets
  /// (the exact product and the top-down factors evaluate all pairs, so batching them pays).
  void matrix(const States& targets, std::vector<float>& out) const {
    const Eigen::Index nt = targets.rows(), n = static_cast<Eigen::Index>(inv_mass.size());
    std::vector<float> t0(nt), t1(nt), t2(nt), t3(nt), acc(nt);
    for (Eigen::Index t = 0; t < nt; ++t) {
      t0[t] = static_cast<float>(targets(t, 0) * inv_bw[0]);
      t1[t] = static_cast<float>(targets(t, 1) * inv_bw[1]);
      t2[t] = static_cast<float>(targets(t, 2) * inv_bw[2]);
      t3[t] = static_cast<float>(targets(t, 3) * inv_bw[3]);
    }
    out.resize(static_cast<std::size_t>(n * nt));
    for (Eigen::Index i = 0; i < n; ++i) {
      std::fill(acc.begin(), acc.end(), 0.0f);
      const float* v0 = scaled.data() + static_cast<std::size_t>(i * kStateDim) * kp;
      for (int m = 0; m < k; ++m) {
        const float a0 = v0[m], a1 = v0[kp + m], a2 = v0[2 * kp + m], a3 = v0[3 * kp + m];
        accumulate_votes(acc.data(), t0.data(), t1.data(), t2.data(), t3.data(), static_cast<int>(nt), a0, a1, a2, a3);
      }
      const float scale = static_cast<float>(norm * inv_mass[static_cast<std::size_t>(i)]);
      for (Eigen::Index t = 0; t < nt; ++t) out[static_cast<std::size_t>(i * nt + t)] = acc[t] * scale;
    }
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
  std::vector<int> perm(static_cast<std::size_t>(votes));
  for (Eigen::Index i = 0; i < n; ++i)
    for (int d = 0; d < kStateDim; ++d) {
      std::iota(perm.begin(), perm.end(), 0);
      for (int m = votes - 1; m > 0; --m) std::swap(perm[m], perm[rng.below(m + 1)]);
      const double width = (hi[d] - lo[d]) / votes;
      for (int m = 0; m < votes; ++m)
        out(i * votes + m, d) = particles(i, d) + lo[d] + (perm[m] + rng.uniform()) * width;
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
  const std::vector<double> boxes_a = state_boxes(xa), boxes_b = state_boxes(xb);
  auto psi = [&](int i, int j) {
    const double* a = xa.data() + static_cast<Eigen::Index>(i) * kStateDim;
    const double* b = xb.data() + static_cast<Eigen::Index>(j) * kStateDim;
    double p = ka(i, b);
    if (p > 0) p *= kb(j, a);
    if (p > 0)
      p *= kNumRelations *
           pot.relation_ab[static_cast<int>(relation_of_boxes(boxes_a.data() + 4 * i, boxes_b.data() + 4 * j))];
    return phi * ((1.0 - eps) * p + eps) + (1.0 - phi);
  };
  Rng rng(opt.seed, 3);
  std::vector<int> ia, ib;
  std::vector<double> w;
  const long long n_pairs = static_cast<long long>(xa.rows()) * xb.rows();
  if (opt.exact || n_pairs <= opt.particles) {
    // All pairs: both messages as matrices first (vectorised), then the consistency term per pair.
    std::vector<float> la, lb;  // la[i * nb + j] = LR_{a->b}(xb_j | xa_i), lb[j * na + i] = LR_{b->a}(xa_i | xb_j)
    ka.matrix(xb, la);
    kb.matrix(xa, lb);
    const Eigen::Index na = xa.rows(), nb = xb.rows();
    std::vector<float> lbt(lb.size());  // lb transposed to [i][j]: the pair loop then reads both rows in order
    for (Eigen::Index j = 0; j < nb; ++j)
      for (Eigen::Index i = 0; i < na; ++i) lbt[static_cast<std::size_t>(i * nb + j)] = lb[static_cast<std::size_t>(j * na + i)];
    ia.resize(static_cast<std::size_t>(n_pairs));
    ib.resize(static_cast<std::size_t>(n_pairs));
    w.resize(static_cast<std::size_t>(n_pairs));
    std::size_t n = 0;
    double rel[kNumRelations];
    for (int r = 0; r < kNumRelations; ++r) rel[r] = kNumRelations * pot.relation_ab[static_cast<std::size_t>(r)];
    for (int i = 0; i < na; ++i) {
      if (wa[i] <= 0) continue;
      const double* ba = boxes_a.data() + 4 * i;
      for (int j = 0; j < nb; ++j) {
        if (wb[j] <= 0) continue;
        double p = static_cast<double>(la[static_cast<std::size_t>(i * nb + j)]) * lbt[static_cast<std::size_t>(i * nb + j)];
        p *= rel[static_cast<int>(relation_of_boxes(ba, boxes_b.data() + 4 * j))];
        ia[n] = i;
        ib[n] = j;
        w[n++] = wa[i] * wb[j] * (phi * ((1.0 - eps) * p + eps) + (1.0 - phi));
      }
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
  const auto best = std::max_element(w.begin(), w.end()) - w.begin();
  r.best_a = ia[static_cast<std::size_t>(best)];
  r.best_b = ib[static_cast<std::size_t>(best)];
  r.best_weight = w[static_cast<std::size_t>(best)] / total;
  if (static_cast<int>(w.size()) <= opt.particles && (opt.exact || n_pairs <= opt.particles)) {
    r.index_a = ia;
    r.index_b = ib;
    r.weight.resize(w.size());
    for (std::size_t m = 0; m < w.size(); ++m) r.weight[m] = w[m] / total;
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
  const std::vector<double> boxes_t = state_boxes(targets), boxes_s = state_boxes(sources);
  std::vector<float> lr;  // lr[j * n_targets + t]
  kern.matrix(targets, lr);
  const Eigen::Index nt = targets.rows();
  for (Eigen::Index t = 0; t < nt; ++t) {
    double s = 0.0;
    for (Eigen::Index j = 0; j < sources.rows(); ++j) {
      if (ws[j] <= 0) continue;
      double p = lr[static_cast<std::size_t>(j * nt + t)];
      if (p > 0)
        p *= kNumRelations *
             pot.relation_ab[static_cast<int>(relation_of_boxes(boxes_t.data() + 4 * t, boxes_s.data() + 4 * j))];
      s += ws[j] * p;
    }
    f[t] = phi * ((1.0 - pot.outlier) * s / total + pot.outlier) + (1.0 - phi);
  }
  return f;
}

}  // namespace holoscene::context
