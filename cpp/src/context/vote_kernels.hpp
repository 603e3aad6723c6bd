#pragma once
// Internal: the vectorised kernels of the context message products (mixture_product.cpp, its only user; it
// compiles them with no-trapping-math). Branch-free math (exp, the normal CDF, min / max) and the loops
// over votes, targets and pairs, each compiled in SIMD variants where GCC can dispatch at load time.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace holoscene::context::kernels {
namespace {  // internal linkage, as in the one source file that includes this

constexpr double kCutoffZ2 = 36.0;  // kernel terms beyond 6 sigma are below 1e-7 of the peak: skipped
constexpr int kTile = 16;           // targets per register tile of the vote kernel (one AVX-512 vector of floats)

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

// std::max, std::min, std::fabs and std::isfinite are not inlined into this file's functions (their
// optimisation options differ: no-trapping-math), which stops the loops from vectorising; these are.
inline double max_of(double a, double b) { return a < b ? b : a; }  // std::max(a, b)
inline double min_of(double a, double b) { return b < a ? b : a; }  // std::min(a, b)
inline double abs_of(double x) { return x < 0 ? -x : x; }
inline bool finite(double x) { return abs_of(x) <= std::numeric_limits<double>::max(); }  // false for NaN

/// exp(x) for x <= 0 in double to ~1e-15 relative (2^n by the exponent bits, Cody-Waite reduction, a
/// degree-12 Taylor series of e^g, |g| <= ln2 / 2), branch-free so the normal CDF below vectorises.
inline double exp_neg(double x) {
  x = x < -700.0 ? -700.0 : x;
  constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52: the mantissa rounds to an integer
  const double r = x * 1.4426950408889634 + kRound;
  std::int64_t ri;
  std::memcpy(&ri, &r, sizeof ri);
  const std::int64_t n = ri - 0x4338000000000000ll;
  const double nd = r - kRound;
  const double g = (x - nd * 6.93147180369123816490e-01) - nd * 1.90821492927058770002e-10;  // ln2 hi + lo
  double p = 1.0 / 479001600;  // 1 / 12!, then Horner down to 1 / 0! (written out: a loop would not vectorise)
  p = p * g + 1.0 / 39916800;
  p = p * g + 1.0 / 3628800;
  p = p * g + 1.0 / 362880;
  p = p * g + 1.0 / 40320;
  p = p * g + 1.0 / 5040;
  p = p * g + 1.0 / 720;
  p = p * g + 1.0 / 120;
  p = p * g + 1.0 / 24;
  p = p * g + 1.0 / 6;
  p = p * g + 0.5;
  p = p * g + 1.0;
  p = p * g + 1.0;
  const std::int64_t bits = (n + 1023) << 52;
  double scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

/// Standard normal CDF to 1.5e-7 (Abramowitz & Stegun 7.1.26 for erf): std::erfc, then std::exp, made up
/// most of the cost of a product (it runs for every vote and dimension); branch-free so it vectorises.
inline double normal_cdf(double z) {
  const double x = abs_of(z) * M_SQRT1_2;
  const double t = 1.0 / (1.0 + 0.3275911 * x);
  const double poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
  const double half_erfc = 0.5 * poly * exp_neg(-x * x);  // 0.5 erfc(|z| / sqrt 2)
  return z >= 0 ? 1.0 - half_erfc : half_erfc;
}

// The hot loops, compiled for AVX-512, AVX2 and the baseline on x86-64 GCC and picked at load time, so the
// baseline build still uses wide vectors where the CPU has them (HOLOSCENE_PORTABLE leaves the dispatch out, as
// on other CPUs). Every variant does the same IEEE operations in the same order (no FMA: -ffp-contract=off; no
// reassociation: each sum keeps its order), so all give identical results.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__) && !defined(HOLOSCENE_PORTABLE)
#define HOLOSCENE_VOTE_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define HOLOSCENE_VOTE_CLONES
#endif

/// p[m] *= the mass inside [lo, hi] of the 1-D kernel around each of n votes v (one dimension of box_mass,
/// over all votes at once so it vectorises; an infinite bound contributes 0 or 1 as there).
HOLOSCENE_VOTE_CLONES void multiply_box_probability(double* __restrict p, const double* __restrict v, int n, double lo,
                                               double hi, double bw) {
  // An infinite bound contributes through 0 / 1 factors (a loop-invariant bool select does not vectorise).
  const double on_lo = finite(lo) ? 1.0 : 0.0, on_hi = finite(hi) ? 1.0 : 0.0;
  const double l = finite(lo) ? lo : 0.0, h = finite(hi) ? hi : 0.0;
  for (int m = 0; m < n; ++m) {  // both bounds evaluated, then weighted: no control flow in the loop
    const double a = normal_cdf((l - v[m]) / bw) * on_lo;
    const double b = normal_cdf((h - v[m]) / bw) * on_hi + (1.0 - on_hi);
    p[m] *= max_of(b - a, 0.0);
  }
}

/// out[t] = scale * sum over the k votes of exp(-|target_t - vote|^2 / 2), terms beyond the cutoff 0
/// (coordinates pre-scaled; n a multiple of kTile). A register tile of kTile targets takes all k votes before
/// it is stored, each vote's term added in vote order.
HOLOSCENE_VOTE_CLONES void kernel_row(float* __restrict out, const float* __restrict p0, const float* __restrict p1,
                                 const float* __restrict p2, const float* __restrict p3, int n,
                                 const float* __restrict v0, const float* __restrict v1, const float* __restrict v2,
                                 const float* __restrict v3, int k, float scale) {
  for (int t0 = 0; t0 < n; t0 += kTile) {
    float acc[kTile] = {};
    for (int m = 0; m < k; ++m) {
      const float a0 = v0[m], a1 = v1[m], a2 = v2[m], a3 = v3[m];
      for (int l = 0; l < kTile; ++l) {  // a map over the tile: vectorises
        const float a = p0[t0 + l] - a0, b = p1[t0 + l] - a1, c = p2[t0 + l] - a2, e = p3[t0 + l] - a3;
        const float z2 = a * a + b * b + c * c + e * e;
        acc[l] += z2 < static_cast<float>(kCutoffZ2) ? fast_exp_neg(-0.5f * z2) : 0.0f;
      }
    }
    for (int l = 0; l < kTile; ++l) out[t0 + l] = acc[l] * scale;
  }
}

/// The transposed map: out[j] = scale[j] * sum over source j's k votes for one target x (pre-scaled);
/// votes laid out [dim][vote][source] with `stride` sources per row (a multiple of kTile, n rounded up).
HOLOSCENE_VOTE_CLONES void kernel_column(float* __restrict out, const float* __restrict votes, int stride, int n, int k,
                                    const float* __restrict scale, float x0, float x1, float x2, float x3) {
  const float *v0 = votes, *v1 = v0 + k * stride, *v2 = v1 + k * stride, *v3 = v2 + k * stride;
  for (int j0 = 0; j0 < n; j0 += kTile) {
    float acc[kTile] = {};
    for (int m = 0; m < k; ++m) {
      const int o = m * stride + j0;
      for (int l = 0; l < kTile; ++l) {
        const float a = x0 - v0[o + l], b = x1 - v1[o + l], c = x2 - v2[o + l], e = x3 - v3[o + l];
        const float z2 = a * a + b * b + c * c + e * e;
        acc[l] += z2 < static_cast<float>(kCutoffZ2) ? fast_exp_neg(-0.5f * z2) : 0.0f;
      }
    }
    for (int l = 0; l < kTile; ++l) out[j0 + l] = acc[l] * scale[j0 + l];
  }
}

/// table[relation_of_boxes(a, b_j)] for every box j of `b`: relation_of_boxes's tests as selects, so the
/// loop vectorises (the branches of the per-pair call were mispredicted on most pairs).
HOLOSCENE_VOTE_CLONES void relation_row(double* __restrict out, const double* a, double area_a, const double* __restrict bx0,
                                   const double* __restrict by0, const double* __restrict bx1,
                                   const double* __restrict by1, const double* __restrict area_b, int n,
                                   const double* table) {
  constexpr double kContain = 0.8;  // relation_of_boxes's default
  const double a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3], cv_a = 0.5 * (a[1] + a[3]);
  const double t_in = table[0], t_around = table[1], t_above = table[2], t_below = table[3], t_beside = table[4];
  for (int j = 0; j < n; ++j) {  // every value loaded, every test made (&, not &&): no control flow
    const double b0 = bx0[j], b1 = by0[j], b2 = bx1[j], b3 = by1[j], area = area_b[j];
    const double ix = max_of(min_of(a2, b2) - max_of(a0, b0), 0.0);
    const double iy = max_of(min_of(a3, b3) - max_of(a1, b1), 0.0);
    const double inter = ix * iy;
    const bool inside = (area_a > 0) & (inter >= kContain * area_a) & (area_a <= area);
    const bool around = (area > 0) & (inter >= kContain * area) & (area < area_a);
    const double other = cv_a < b1 ? t_above : cv_a > b3 ? t_below : t_beside;
    out[j] = inside ? t_in : around ? t_around : other;
  }
}

/// One row of the exact product: w[j] = wa wb_j [phi ((1 - eps) la_j lb_j rel_j + eps) + (1 - phi)].
HOLOSCENE_VOTE_CLONES void weight_row(double* __restrict w, const float* __restrict la, const float* __restrict lb,
                                 const double* __restrict rel, const double* __restrict wb, int n, double wa,
                                 double phi, double eps) {
  for (int j = 0; j < n; ++j) {
    const double p = static_cast<double>(la[j]) * lb[j] * rel[j];
    w[j] = wa * wb[j] * (phi * ((1.0 - eps) * p + eps) + (1.0 - phi));
  }
}

/// Index of the first largest of n > 0 values, as std::max_element (the maximum taken in 8 lanes, so it
/// vectorises; values are finite, so the first equal one is the one std::max_element finds).
HOLOSCENE_VOTE_CLONES std::size_t first_max(const double* __restrict w, std::size_t n) {
  double lane[8];
  for (int l = 0; l < 8; ++l) lane[l] = w[0];
  const std::size_t n8 = n / 8 * 8;
  for (std::size_t m = 0; m < n8; m += 8)
    for (int l = 0; l < 8; ++l) lane[l] = max_of(lane[l], w[m + l]);
  double best = lane[0];
  for (int l = 1; l < 8; ++l) best = max_of(best, lane[l]);
  for (std::size_t m = n8; m < n; ++m) best = max_of(best, w[m]);
  std::size_t m = 0;
  while (w[m] != best) ++m;
  return m;
}

/// The next n outputs of the splitmix64 stream at state s (Rng::next), at once: output m hashes
/// s + (m + 1) golden, so the outputs are independent and the loop vectorises.
HOLOSCENE_VOTE_CLONES void splitmix_stream(std::uint64_t s, std::uint64_t* __restrict out, std::size_t n) {
  for (std::size_t m = 0; m < n; ++m) {
    std::uint64_t z = s + (m + 1) * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    out[m] = z ^ (z >> 31);
  }
}

/// w[m] /= total for all n values.
HOLOSCENE_VOTE_CLONES void divide_all(double* __restrict w, std::size_t n, double total) {
  for (std::size_t m = 0; m < n; ++m) w[m] = w[m] / total;
}

}  // namespace
}  // namespace holoscene::context::kernels
