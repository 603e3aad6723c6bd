// Tests of the Semi-Global Matching kernels against naive scalar references.
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <random>
#include <utility>
#include <stdexcept>
#include <vector>

#include "holoscene/core/threads.hpp"
#include "holoscene/stereo/ground.hpp"
#include "holoscene/stereo/sgm.hpp"
#include "stereo/sgm_kernels.hpp"

using namespace holoscene::stereo;
using namespace holoscene::stereo::detail;

namespace {

std::vector<uint8_t> random_image(int w, int h, unsigned seed, int levels = 256) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(0, levels - 1);
  std::vector<uint8_t> img(size_t(w) * h);
  for (auto& v : img) v = uint8_t(u(rng) * (255 / std::max(1, levels - 1)));
  return img;
}

std::vector<uint64_t> naive_census(const std::vector<uint8_t>& img, int w, int h, int ww, int wh) {
  std::vector<uint64_t> out(size_t(w) * h);
  auto at = [&](int x, int y) { return img[size_t(std::clamp(y, 0, h - 1)) * w + std::clamp(x, 0, w - 1)]; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint64_t bits = 0;
      for (int j = -wh / 2; j <= wh / 2; ++j)
        for (int i = -ww / 2; i <= ww / 2; ++i) {
          if (i == 0 && j == 0) continue;
          bits = (bits << 1) | (at(x + i, y + j) < at(x, y) ? 1u : 0u);
        }
      out[size_t(y) * w + x] = bits;
    }
  return out;
}

// Naive path aggregation of one direction r = (dx, dy), int arithmetic, straight from the SGM recursion.
std::vector<int> naive_path(const std::vector<uint8_t>& cost, const std::vector<uint8_t>& img, int w, int h, int nd,
                            const Penalties& pen, int dx, int dy) {
  std::vector<int> L(size_t(w) * h * nd, 0);
  std::vector<int> ys(h), xs(w);
  for (int i = 0; i < h; ++i) ys[i] = dy >= 0 ? i : h - 1 - i;
  for (int i = 0; i < w; ++i) xs[i] = dx >= 0 ? i : w - 1 - i;
  for (int y : ys)
    for (int x : xs) {
      const size_t p = (size_t(y) * w + x) * nd;
      const int qx = x - dx, qy = y - dy;
      if (qx < 0 || qx >= w || qy < 0 || qy >= h) {
        for (int d = 0; d < nd; ++d) L[p + d] = cost[p + d];
        continue;
      }
      const size_t q = (size_t(qy) * w + qx) * nd;
      int mq = INT_MAX;
      for (int d = 0; d < nd; ++d) mq = std::min(mq, L[q + d]);
      const int p2 = pen.p2_table[std::abs(int(img[size_t(y) * w + x]) - int(img[size_t(qy) * w + qx]))];
      for (int d = 0; d < nd; ++d) {
        int best = L[q + d];
        if (d > 0) best = std::min(best, L[q + d - 1] + pen.p1);
        if (d + 1 < nd) best = std::min(best, L[q + d + 1] + pen.p1);
        best = std::min(best, mq + p2);
        L[p + d] = cost[p + d] + best - mq;
      }
    }
  return L;
}

struct Case {
  int w, h, nd;
};

}  // namespace

TEST(StereoCensus, MatchesNaiveReference) {
  const Case cases[] = {{31, 17, 0}, {7, 5, 0}, {1, 1, 0}, {64, 9, 0}};
  const int wins[][2] = {{9, 7}, {5, 5}, {3, 3}, {7, 9}, {1, 3}};
  unsigned seed = 1;
  for (const auto& c : cases)
    for (const auto& win : wins) {
      const auto img = random_image(c.w, c.h, seed++, 8);  // few levels: many ties
      std::vector<uint64_t> got(size_t(c.w) * c.h);
      census(img.data(), c.w, c.h, win[0], win[1], got.data());
      EXPECT_EQ(got, naive_census(img, c.w, c.h, win[0], win[1])) << c.w << "x" << c.h << " win " << win[0] << "x"
                                                                 << win[1];
    }
}

TEST(StereoCost, HammingMatchesNaive) {
  const int w = 29, h = 6;
  std::mt19937_64 rng(7);
  std::vector<uint64_t> cl(size_t(w) * h), cr(size_t(w) * h);
  for (auto& v : cl) v = rng() >> 1;
  for (auto& v : cr) v = rng() >> 1;
  // includes 64 and 128 disparities (the sizes the benchmark and the defaults use)
  const int ranges[][2] = {{0, 16}, {-5, 8}, {3, 37}, {-20, -3}, {0, 1}, {0, 64}, {-10, 118}, {5, 69}, {-64, 0}};
  for (const auto& r : ranges) {
    const int dmin = r[0], nd = r[1] - r[0];
    std::vector<uint8_t> got(size_t(w) * h * nd);
    hamming_cost(cl.data(), cr.data(), w, h, dmin, nd, got.data());
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < nd; ++k) {
          const int xr = std::clamp(x - (dmin + k), 0, w - 1);
          const int want = __builtin_popcountll(cl[size_t(y) * w + x] ^ cr[size_t(y) * w + xr]);
          ASSERT_EQ(int(got[(size_t(y) * w + x) * nd + k]), want) << x << "," << y << " k=" << k << " dmin=" << dmin;
        }
  }
}

TEST(StereoAggregation, EveryDirectionMatchesNaive) {
  const Case cases[] = {{23, 17, 13}, {16, 5, 16}, {9, 11, 37}, {1, 7, 5}, {8, 1, 3}, {12, 10, 1}, {7, 6, 64}, {6, 5, 100}};
  unsigned seed = 11;
  for (const auto& c : cases) {
    std::mt19937 rng(seed++);
    std::uniform_int_distribution<int> uc(0, 63);
    std::vector<uint8_t> cost(size_t(c.w) * c.h * c.nd);
    for (auto& v : cost) v = uint8_t(uc(rng));
    const auto img = random_image(c.w, c.h, seed++);
    // p2 = 130: path costs fit in uint8 (9 + 130 + 63 <= 255); p2 = 300: the int16 variant.
    for (const auto& pg : {std::pair<int, float>{130, 0.f}, {130, 20.f}, {300, 0.f}, {300, 30.f}}) {
      const Penalties pen = make_penalties(9, pg.first, pg.second);
      const PassState probe(cost.data(), img.data(), c.w, c.h, c.nd, pen, 1, 0xFu, 63);
      EXPECT_EQ(probe.narrow, pg.first == 130);
      std::vector<std::vector<int>> naive(8);
      for (int r = 0; r < 8; ++r) {
        naive[r] = naive_path(cost, img, c.w, c.h, c.nd, pen, kDirDx[r], kDirDy[r]);
        const auto got = aggregate(cost.data(), img.data(), c.w, c.h, c.nd, pen, 1u << r, 63);
        ASSERT_EQ(got.size(), naive[r].size());
        for (size_t i = 0; i < got.size(); ++i)
          ASSERT_EQ(int(got[i]), naive[r][i]) << "direction " << r << " case " << c.w << "x" << c.h << "x" << c.nd
                                              << " at " << i;
      }
      // 4- and 8-path modes: fused kernels (AVX-512 when the CPU has it, and the portable one)
      for (unsigned mask : {kMask4, kMask8})
        for (bool avx512 : {true, false}) {
          const auto got = aggregate(cost.data(), img.data(), c.w, c.h, c.nd, pen, mask, 63, avx512);
          for (size_t i = 0; i < got.size(); ++i) {
            int want = 0;
            for (int r = 0; r < 8; ++r)
              if (mask & (1u << r)) want += naive[r][i];
            ASSERT_EQ(int(got[i]), want) << "mask " << mask << " avx512 " << avx512 << " at " << i;
          }
        }
    }
  }
}

// The forward pass written with non-temporal stores straight into an aligned volume equals the naive sums
// of its directions (where the streaming kernel applies: AVX-512 CPU, uint8 path costs, D % 32 == 0).
TEST(StereoAggregation, StreamedForwardPassMatchesNaive) {
  const Case cases[] = {{23, 9, 32}, {11, 7, 64}, {5, 4, 96}, {40, 3, 64}};
  unsigned seed = 101;
  for (const auto& c : cases) {
    std::mt19937 rng(seed++);
    std::uniform_int_distribution<int> uc(0, 63);
    std::vector<uint8_t> cost(size_t(c.w) * c.h * c.nd);
    for (auto& v : cost) v = uint8_t(uc(rng));
    const auto img = random_image(c.w, c.h, seed++);
    const Penalties pen = make_penalties(9, 130, 20.f);
    for (unsigned mask : {kMask4 & 0xFu, kMask8 & 0xFu}) {
      PassState st(cost.data(), img.data(), c.w, c.h, c.nd, pen, 1, mask, 63);
      const size_t rs = size_t(c.w) * c.nd;
      std::vector<int16_t> buf(rs * c.h + 32, -1), row(rs);
      int16_t* S = buf.data() + ((64 - (reinterpret_cast<uintptr_t>(buf.data()) & 63u)) & 63u) / 2;
      bool streamed = true;
      for (int y = 0; y < c.h; ++y) {
        const bool ok = pass_row_stream(st, y, S + y * rs);
        if (y == 0) streamed = ok;
        ASSERT_EQ(ok, streamed) << "row " << y;
        if (!ok) {
          pass_row(st, y, nullptr, row.data());
          stream_copy(row.data(), S + y * rs, rs);
        }
      }
      stream_fence();
      if (cpu_has_avx512()) EXPECT_TRUE(streamed);
      // misaligned destination: never streamed
      PassState st2(cost.data(), img.data(), c.w, c.h, c.nd, pen, 1, mask, 63);
      EXPECT_FALSE(pass_row_stream(st2, 0, S + 1));
      std::vector<int> want(rs * c.h, 0);
      for (int r = 0; r < 4; ++r) {
        if (!(mask & (1u << r))) continue;
        const auto n = naive_path(cost, img, c.w, c.h, c.nd, pen, kDirDx[r], kDirDy[r]);
        for (size_t i = 0; i < want.size(); ++i) want[i] += n[i];
      }
      for (size_t i = 0; i < want.size(); ++i)
        ASSERT_EQ(int(S[i]), want[i]) << "case " << c.w << "x" << c.h << "x" << c.nd << " mask " << mask
                                      << " streamed " << streamed << " at " << i;
    }
  }
}

TEST(StereoAggregation, AdaptiveP2Table) {
  const Penalties pen = make_penalties(8, 120, 10.f);
  EXPECT_EQ(pen.p2_table[0], 120);
  EXPECT_EQ(pen.p2_table[10], 60);
  EXPECT_EQ(pen.p2_table[255], 9);  // never below p1 + 1
  const Penalties flat = make_penalties(8, 120, 0.f);
  for (int g = 0; g < 256; ++g) EXPECT_EQ(flat.p2_table[g], 120);
}

TEST(StereoSubpixel, ParabolaMatchesAnalyticMinimum) {
  for (double d0 : {-0.5, -0.37, -0.1, 0.0, 0.25, 0.49}) {
    const double a = 40.0, c = 100.0;
    auto f = [&](double t) { return a * (t - d0) * (t - d0) + c; };
    // Integer costs: scale so rounding is exact (a * (t - d0)^2 sampled at t = -1, 0, 1 with d0 on a 1/100 grid).
    const int c0 = int(std::lround(f(-1) * 10000)), c1 = int(std::lround(f(0) * 10000)),
              c2 = int(std::lround(f(1) * 10000));
    EXPECT_NEAR(parabola_offset(c0, c1, c2), d0, 1e-5) << d0;
  }
  EXPECT_EQ(parabola_offset(5, 5, 5), 0.f);  // flat: no refinement
}

TEST(StereoWta, LeftRightCheckOnConstructedCase) {
  const int W = 12, D = 5;
  std::vector<int16_t> S(size_t(W) * D, 50);
  for (int x = 0; x < W; ++x) S[size_t(x) * D + 1] = 0;  // everybody: k = 1 (consistent)
  // x = 8 prefers k = 4: its right pixel xr = 4 prefers k = 1 (from x = 5): inconsistent by 3.
  S[8 * D + 1] = 50;
  S[8 * D + 4] = 0;
  WtaParams p;
  p.dmin = 0;
  p.subpixel = false;
  p.lr_max_diff = 1;
  std::vector<float> disp(W);
  std::vector<int16_t> work(3 * W);
  for (int impl = 0; impl < 2; ++impl) {
    (impl ? wta_row_scalar : wta_row)(S.data(), W, D, p, disp.data(), work.data());
    for (int x = 0; x < W; ++x) {
      if (x == 8)
        EXPECT_TRUE(std::isnan(disp[x])) << impl;
      else
        EXPECT_EQ(disp[x], 1.f) << x << " impl " << impl;
    }
  }
  p.lr_max_diff = 3;  // tolerance 3: consistent
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_EQ(disp[8], 4.f);
  p.lr_max_diff = -1;  // check off
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_EQ(disp[8], 4.f);
  // Offset range: dmin = 10 shifts the output and the right pixel; x = 8 has no right pixel (8 - 14 < 0).
  p.dmin = 10;
  p.lr_max_diff = 1;
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_EQ(disp[8], 14.f);
}

TEST(StereoWta, WeakDisparitiesFailTheLeftRightCheckByOnePixel) {
  // as LeftRightCheckRejectsInconsistentPixel: x = 8 (k = 4) is inconsistent by 3 with its right pixel
  const int W = 20, D = 6;
  std::vector<int16_t> S(size_t(W) * D, 100);
  for (int x = 0; x < W; ++x) S[size_t(x) * D + 1] = 0;
  S[8 * D + 1] = 50;
  S[8 * D + 4] = 0;
  WtaParams p;
  p.subpixel = false;
  std::vector<float> disp(W), weak(W, 7.f);
  std::vector<int16_t> work(3 * W);
  p.weak = weak.data();
  for (int lr : {2, 1}) {  // 3 = lr + 1: weak; 3 = lr + 2: not kept
    p.lr_max_diff = lr;
    for (int impl = 0; impl < 2; ++impl) {
      (impl ? wta_row_scalar : wta_row)(S.data(), W, D, p, disp.data(), work.data());
      EXPECT_TRUE(std::isnan(disp[8]));
      for (int x = 0; x < W; ++x)
        if (x == 8 && lr == 2)
          EXPECT_EQ(weak[x], 4.f);
        else
          EXPECT_TRUE(std::isnan(weak[x])) << x << " lr " << lr << " impl " << impl;
    }
  }
}

TEST(StereoPost, SupportKeepsWeakPixelsWithAgreeingCheckedNeighbours) {
  const int W = 5, H = 4;
  const float n = NAN;
  // checked disparities (NaN at the weak pixels and at the rejected ones)
  std::vector<float> disp = {10, 10, 10, 30, 30,
                             10, n,  10, n,  30,
                             10, 10, n,  30, 30,
                             n,  n,  n,  n,  n};
  std::vector<float> weak(disp.size(), n);
  weak[1 * W + 1] = 10.5f;  // 7 checked neighbours within 1 px (the weak (2, 2) does not count)
  weak[2 * W + 2] = 10.8f;  // 2 within 1 px (the 10s), one at 30, 2 weak, 3 rejected
  weak[1 * W + 3] = 28.5f;  // 4 at 30 are 1.5 away: none agree
  for (int need : {2, 7, 8}) {
    std::vector<float> d = disp;
    support_rows(d.data(), weak.data(), W, H, need, 0, 2);  // two bands, any order: same result
    support_rows(d.data(), weak.data(), W, H, need, 2, H);
    EXPECT_EQ(d[1 * W + 1] == 10.5f, need <= 7) << need;
    EXPECT_EQ(d[2 * W + 2] == 10.8f, need <= 2) << need;
    EXPECT_TRUE(std::isnan(d[1 * W + 3]));
    for (size_t i = 0; i < d.size(); ++i)
      if (std::isnan(weak[i])) EXPECT_TRUE(std::isnan(d[i]) ? std::isnan(disp[i]) : d[i] == disp[i]) << i;
  }
}

TEST(StereoWta, UniquenessRejectsAmbiguousMinimum) {
  const int W = 1, D = 8;
  std::vector<int16_t> S = {100, 100, 20, 21, 100, 100, 22, 100};
  WtaParams p;
  p.subpixel = false;
  std::vector<float> disp(W);
  std::vector<int16_t> work(3 * W);
  p.uniqueness = 5;  // 22 * 0.95 = 20.9 > 20 -> unique (the 21 next to the best does not count)
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_EQ(disp[0], 2.f);
  p.uniqueness = 15;  // 22 * 0.85 = 18.7 < 20 -> ambiguous
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_TRUE(std::isnan(disp[0]));
  std::vector<float> weak(W, 7.f);  // kept as weak (for the neighbour support) with the left-right check on
  p.weak = weak.data();
  p.lr_max_diff = 1;
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_TRUE(std::isnan(disp[0]));
  EXPECT_EQ(weak[0], 2.f);
  p.uniqueness = 5;  // unique and left-right consistent: not weak
  wta_row(S.data(), W, D, p, disp.data(), work.data());
  EXPECT_EQ(disp[0], 2.f);
  EXPECT_TRUE(std::isnan(weak[0]));
}

TEST(StereoWta, VectorAndScalarVariantsAgree) {
  std::mt19937 rng(3);
  for (int D : {1, 2, 3, 13, 16, 17, 40, 64, 100}) {
    const int W = 57;
    std::uniform_int_distribution<int> u(0, 300);
    std::vector<int16_t> S(size_t(W) * D);
    for (auto& v : S) v = int16_t(u(rng));
    for (int dmin : {-7, 0, 5}) {
      WtaParams p;
      p.dmin = dmin;
      p.uniqueness = 3;
      p.lr_max_diff = 1;
      std::vector<float> a(W), b(W), wa(W), wb(W);  // disparities and weak disparities
      std::vector<int16_t> work(3 * W);
      p.weak = wb.data();
      wta_row_scalar(S.data(), W, D, p, b.data(), work.data());
      p.weak = wa.data();
      std::vector<void (*)(const int16_t*, int, int, const WtaParams&, float*, int16_t*)> variants = {&wta_row};
#if HOLOSCENE_X86_KERNELS
      if (cpu_has_avx2()) variants.push_back(&wta_row_avx2);
      if (cpu_has_avx512()) variants.push_back(&wta_row_avx512);
#endif
      for (size_t v = 0; v < variants.size(); ++v) {
        variants[v](S.data(), W, D, p, a.data(), work.data());
        for (int x = 0; x < W; ++x) {
          if (std::isnan(b[x]))
            EXPECT_TRUE(std::isnan(a[x])) << "variant " << v << " D " << D << " x " << x;
          else
            EXPECT_EQ(a[x], b[x]) << "variant " << v << " D " << D << " x " << x;
          if (std::isnan(wb[x]))
            EXPECT_TRUE(std::isnan(wa[x])) << "weak, variant " << v << " D " << D << " x " << x;
          else
            EXPECT_EQ(wa[x], wb[x]) << "weak, variant " << v << " D " << D << " x " << x;
        }
      }
    }
  }
}

// The second pass fused with the winner-take-all (pass_row_wta, where it applies: AVX-512 CPU, uint8 path
// costs; sums in registers for D <= 64, from a pixel scratch above) gives the disparities of pass_row followed
// by wta_row_scalar, in both scan directions and for every bookkeeping option (ties included: small costs make
// many equal sums).
TEST(StereoWta, FusedWithSecondPassMatchesSeparate) {
  struct WCase { int w, h, nd, dmin, cmax; };
  const WCase cases[] = {{37, 6, 64, 0, 63}, {29, 5, 50, -7, 5}, {41, 4, 16, 3, 2}, {19, 5, 33, -20, 63},
                         {50, 3, 7, 0, 1}, {64, 4, 64, -63, 40}, {23, 4, 100, -7, 63}, {17, 3, 128, 5, 63},
                         {13, 3, 256, -100, 20}, {11, 3, 65, 0, 2}, {40, 3, 200, 30, 63}, {9, 3, 97, -90, 1}};
  unsigned seed = 301;
  const bool avx512 = cpu_has_avx512();
  for (const auto& c : cases) {
    std::mt19937 rng(seed++);
    std::uniform_int_distribution<int> uc(0, c.cmax);
    std::vector<uint8_t> cost(size_t(c.w) * c.h * c.nd);
    for (auto& v : cost) v = uint8_t(uc(rng));
    const auto img = random_image(c.w, c.h, seed++);
    const Penalties pen = make_penalties(9, 130, 20.f);
    const size_t rs = size_t(c.w) * c.nd;
    for (unsigned mask : {kMask4 & 0xFu, kMask8 & 0xFu})
      for (int sign : {1, -1})
        for (int opt = 0; opt < 4; ++opt) {
          WtaParams p;
          p.dmin = c.dmin;
          p.uniqueness = opt == 1 ? 0 : (opt == 3 ? 30 : 5);
          p.lr_max_diff = opt == 2 ? -1 : (opt == 3 ? 0 : 1);
          p.subpixel = opt != 1;
          std::vector<int16_t> sin(rs * c.h);
          std::uniform_int_distribution<int> us(0, 3 * c.cmax + 3);
          for (auto& v : sin) v = int16_t(us(rng));
          PassState a(cost.data(), img.data(), c.w, c.h, c.nd, pen, sign, mask, 63);
          PassState b(cost.data(), img.data(), c.w, c.h, c.nd, pen, sign, mask, 63);
          std::vector<int16_t> row(rs), work(wta_work_size(c.w, c.nd), 7), work2(3 * size_t(c.w));
          std::vector<float> got(c.w), want(c.w);
          for (int j = 0; j < c.h; ++j) {
            const int y = sign > 0 ? j : c.h - 1 - j;
            const bool fused = pass_row_wta(a, y, sin.data() + y * rs, p, got.data(), work.data());
            ASSERT_EQ(fused, avx512);
            if (!fused) return;
            pass_row(b, y, sin.data() + y * rs, row.data());
            wta_row_scalar(row.data(), c.w, c.nd, p, want.data(), work2.data());
            for (int x = 0; x < c.w; ++x) {
              if (std::isnan(want[x]))
                ASSERT_TRUE(std::isnan(got[x])) << "D " << c.nd << " sign " << sign << " opt " << opt << " x " << x;
              else
                ASSERT_EQ(got[x], want[x]) << "D " << c.nd << " sign " << sign << " opt " << opt << " x " << x;
            }
          }
        }
  }
}

TEST(StereoPost, SpecklesRemovedAndLargeRegionsKept) {
  const int W = 20, H = 10;
  std::vector<float> d(size_t(W) * H, 10.f);
  for (int y = 2; y < 4; ++y)
    for (int x = 2; x < 4; ++x) d[size_t(y) * W + x] = 30.f;  // 4-pixel speckle
  filter_speckles(d.data(), W, H, 5, 1.f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const bool speckle = y >= 2 && y < 4 && x >= 2 && x < 4;
      EXPECT_EQ(std::isnan(d[size_t(y) * W + x]), speckle) << x << "," << y;
    }
}

TEST(StereoPost, SpeckleLabelsSplitIntoBandsMatchWholeImage) {
  const int W = 53, H = 41;
  std::mt19937 rng(23);
  std::uniform_int_distribution<int> u(0, 3);
  std::bernoulli_distribution hole(0.2);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<float> d(size_t(W) * H);
    for (auto& v : d) v = hole(rng) ? std::numeric_limits<float>::quiet_NaN() : float(u(rng));
    std::vector<float> whole = d, split = d;
    filter_speckles(whole.data(), W, H, 12, 1.f);
    SpeckleLabels sl(split.data(), W, H, 1.f);
    const int cuts[] = {0, 7, 20, 21, H};
    for (int i = 0; i + 1 < 5; ++i) sl.label_rows(cuts[i], cuts[i + 1]);
    for (int i = 1; i + 1 < 5; ++i) sl.merge_seam(cuts[i]);
    sl.apply_rows(0, H, 12);
    int removed = 0;
    for (size_t i = 0; i < d.size(); ++i) {
      ASSERT_EQ(std::isnan(whole[i]), std::isnan(split[i])) << i;
      removed += std::isnan(whole[i]) && !std::isnan(d[i]);
    }
    EXPECT_GT(removed, 0);
  }
}

TEST(StereoPost, MedianOfValidPixelsMatchesNaive) {
  const int W = 37, H = 21;
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.f, 50.f);
  std::bernoulli_distribution hole(0.35);
  for (int ksize : {3, 5}) {
    std::vector<float> d(size_t(W) * H);
    for (auto& v : d) v = hole(rng) ? std::numeric_limits<float>::quiet_NaN() : std::round(u(rng) * 4) / 4;
    std::vector<float> want = d;
    const int r = ksize / 2;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (std::isnan(d[size_t(y) * W + x])) continue;
        std::vector<float> v;
        for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
          for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx)
            if (!std::isnan(d[size_t(yy) * W + xx])) v.push_back(d[size_t(yy) * W + xx]);
        std::sort(v.begin(), v.end());
        want[size_t(y) * W + x] = v[v.size() / 2];
      }
    median_valid(d.data(), W, H, ksize, nullptr);
    for (size_t i = 0; i < d.size(); ++i) {
      if (std::isnan(want[i]))
        EXPECT_TRUE(std::isnan(d[i])) << i;
      else
        EXPECT_EQ(d[i], want[i]) << "ksize " << ksize << " at " << i;
    }
  }
}

TEST(StereoPost, FillHolesIsDenseAndTakesBackground) {
  const int W = 30, H = 9;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> d(size_t(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) d[size_t(y) * W + x] = x < 15 ? 40.f : 10.f;  // foreground left, background right
  for (int y = 0; y < H; ++y)
    for (int x = 13; x < 18; ++x) d[size_t(y) * W + x] = nan;  // occlusion hole at the boundary
  fill_holes(d.data(), W, H, 0.f);
  for (float v : d) EXPECT_FALSE(std::isnan(v));
  for (int y = 0; y < H; ++y)
    for (int x = 13; x < 18; ++x) EXPECT_EQ(d[size_t(y) * W + x], 10.f) << x << "," << y;
  std::vector<float> all(16, nan);
  fill_holes(all.data(), 4, 4, -3.f);
  for (float v : all) EXPECT_EQ(v, -3.f);
}

TEST(StereoSGM, RecoversConstantShiftAndRejectsBadInput) {
  const int W = 96, H = 40, shift = 7;
  const auto tex = random_image(W + 32, H, 5);
  cv::Mat left(H, W, CV_8UC1), right(H, W, CV_8UC1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      left.at<uint8_t>(y, x) = tex[size_t(y) * (W + 32) + x + 16];
      right.at<uint8_t>(y, x) = tex[size_t(y) * (W + 32) + x + 16 + shift];  // right(x) = left(x + shift)
    }
  SGMParams p;
  p.min_disparity = -3;
  p.max_disparity = 20;
  for (int threads : {1, 2}) {
    holoscene::set_num_threads(threads);
    for (int paths : {4, 8}) {
      p.paths = paths;
      const cv::Mat d = compute_disparity(left, right, p);
      ASSERT_EQ(d.type(), CV_32FC1);
      int good = 0, valid = 0;
      for (int y = 0; y < H; ++y)
        for (int x = 20; x < W; ++x) {
          const float v = d.at<float>(y, x);
          if (std::isnan(v)) continue;
          ++valid;
          good += std::fabs(v - shift) <= 0.5f;
        }
      EXPECT_GT(valid, 0.9 * H * (W - 20));
      EXPECT_GT(good, 0.99 * valid);
    }
  }
  holoscene::set_num_threads(0);
  SGMParams bad = p;
  bad.paths = 6;
  EXPECT_THROW(compute_disparity(left, right, bad), std::invalid_argument);
  bad = p;
  bad.max_disparity = W + 1;
  EXPECT_THROW(compute_disparity(left, right, bad), std::invalid_argument);
  bad = p;
  bad.p2 = bad.p1;
  EXPECT_THROW(SGM{bad}, std::invalid_argument);
  EXPECT_THROW(compute_disparity(left, cv::Mat(H, W - 1, CV_8UC1, cv::Scalar(0)), p), std::invalid_argument);
  EXPECT_THROW(compute_disparity(cv::Mat(H, W, CV_16UC1), cv::Mat(H, W, CV_16UC1), p), std::invalid_argument);
}

// The whole pipeline (fused AVX-512 kernels where the CPU has them, passes split between 2 * stages threads)
// gives, for every thread count, exactly the disparities of the generic path: census, cost volume, portable
// aggregation (aggregate with allow_avx512 = false), the scalar winner-take-all and the left-right support
// (support_rows on its weak disparities), for wide and narrow
// disparity ranges (min_disparity != 0 too), both path counts and both path-cost widths.
TEST(StereoSGM, EveryThreadCountMatchesGenericPath) {
  struct RCase { int w, h, dmin, dmax, paths, p2; };
  const RCase cases[] = {{90, 13, 0, 64, 8, 90}, {130, 11, -13, 87, 8, 90}, {150, 9, 5, 133, 4, 90},
                         {280, 7, 0, 256, 8, 90}, {120, 8, -40, 60, 8, 300}, {100, 12, 3, 40, 4, 300}};
  unsigned seed = 701;
  int supported = 0;  // pixels the left-right support kept, over all cases
  for (const auto& c : cases) {
    const auto tex = random_image(c.w + 64, c.h, seed++);
    cv::Mat left(c.h, c.w, CV_8UC1), right(c.h, c.w, CV_8UC1);
    const auto noise = random_image(c.w, c.h, seed++, 4);
    for (int y = 0; y < c.h; ++y)
      for (int x = 0; x < c.w; ++x) {
        left.at<uint8_t>(y, x) = tex[size_t(y) * (c.w + 64) + x + 32];
        right.at<uint8_t>(y, x) = uint8_t(std::min(255, tex[size_t(y) * (c.w + 64) + x + 32 + 9] + noise[y * c.w + x] / 85));
      }
    SGMParams p;
    p.min_disparity = c.dmin;
    p.max_disparity = c.dmax;
    p.paths = c.paths;
    p.p2 = c.p2;
    p.median = 0;
    p.speckle_size = 0;
    p.lr_max_diff = 0;  // weak = 1 px off, and a low support: these small images have supported pixels
    p.lr_support = 3;
    const int W = c.w, H = c.h, D = c.dmax - c.dmin;
    // generic path
    std::vector<uint64_t> cl(size_t(W) * H), cr(size_t(W) * H);
    census(left.ptr<uint8_t>(), W, H, p.census_width, p.census_height, cl.data());
    census(right.ptr<uint8_t>(), W, H, p.census_width, p.census_height, cr.data());
    std::vector<uint8_t> cost(size_t(W) * H * D);
    hamming_cost(cl.data(), cr.data(), W, H, c.dmin, D, cost.data());
    const Penalties pen = make_penalties(p.p1, p.p2, p.p2_gamma);
    const auto S = aggregate(cost.data(), left.ptr<uint8_t>(), W, H, D, pen, c.paths == 8 ? kMask8 : kMask4,
                             p.census_width * p.census_height - 1, false);
    WtaParams wp;
    wp.dmin = p.min_disparity, wp.uniqueness = p.uniqueness, wp.lr_max_diff = p.lr_max_diff, wp.subpixel = p.subpixel;
    // the scalar winner-take-all with its weak disparities, then the left-right support (p.lr_support)
    std::vector<float> want(size_t(W) * H), weak(size_t(W) * H);
    std::vector<int16_t> work(3 * size_t(W));
    for (int y = 0; y < H; ++y) {
      wp.weak = weak.data() + size_t(y) * W;
      wta_row_scalar(S.data() + size_t(y) * W * D, W, D, wp, want.data() + y * W, work.data());
    }
    const auto unsupported = want;
    support_rows(want.data(), weak.data(), W, H, p.lr_support, 0, H);
    for (size_t i = 0; i < want.size(); ++i) supported += std::isnan(unsupported[i]) && !std::isnan(want[i]);
    for (int threads : {1, 2, 3, 4, 8}) {
      holoscene::set_num_threads(threads);
      // post 0: the raw winner-take-all against the generic path; 1: median and speckles (bands per worker,
      // seams merged) and 2: also filling, against the 1-thread result (NaN where it is NaN)
      for (int post : {0, 1, 2}) {
        p.median = post ? 3 : 0;
        p.speckle_size = post ? 20 : 0;
        p.fill = post == 2;
        const cv::Mat d = SGM(p).compute(left, right);
        if (post) {
          if (threads == 1) continue;
          holoscene::set_num_threads(1);
          const cv::Mat d1 = SGM(p).compute(left, right);
          holoscene::set_num_threads(threads);
          for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
              const float g = d.at<float>(y, x), w = d1.at<float>(y, x);
              ASSERT_TRUE(std::isnan(g) == std::isnan(w) && (std::isnan(w) || g == w))
                  << "post " << post << " threads " << threads << " D " << D << " at " << x << "," << y;
            }
          continue;
        }
        int valid = 0;
        for (int y = 0; y < H; ++y)
          for (int x = 0; x < W; ++x) {
            const float g = d.at<float>(y, x), w = want[size_t(y) * W + x];
            valid += !std::isnan(w);
            if (std::isnan(w))
              ASSERT_TRUE(std::isnan(g)) << "threads " << threads << " D " << D << " at " << x << "," << y;
            else
              ASSERT_EQ(g, w) << "threads " << threads << " D " << D << " at " << x << "," << y;
          }
        EXPECT_GT(valid, W * H / 4) << "D " << D;  // a real test: most pixels valid
      }
    }
  }
  EXPECT_GT(supported, 0);  // the weak disparities of the fused kernels were compared too
  holoscene::set_num_threads(0);
}

// ---- ground-fit kernels (holoscene/stereo/ground.hpp) against direct counting ---------------------------

TEST(GroundKernels, VDisparityCountsAndSumsMatchDirectBinning) {
  const int H = 9, W = 7, bins = 6;
  std::vector<float> d(size_t(H) * W);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 7.0f);
  for (auto& x : d) x = u(rng);
  d[0] = NAN, d[1] = INFINITY, d[2] = 2.5f, d[3] = 3.5f;  // invalid pixels; ties round to even
  std::vector<int64_t> counts(size_t(H) * bins);
  std::vector<double> sums(size_t(H) * bins);
  holoscene::stereo::v_disparity_sums(d.data(), H, W, bins, {}, counts.data(), sums.data());
  for (int v = 0; v < H; ++v)
    for (int b = 0; b < bins; ++b) {
      int64_t n = 0;
      double s = 0;
      for (int x = 0; x < W; ++x) {
        const float p = d[size_t(v) * W + x];
        if (std::isfinite(p) && int(std::lrint(p)) == b && std::lrint(p) >= 0) ++n, s += p;
      }
      EXPECT_EQ(counts[size_t(v) * bins + b], n) << v << "," << b;
      EXPECT_EQ(sums[size_t(v) * bins + b], s) << v << "," << b;
    }
  EXPECT_EQ(counts[2], 1);  // 2.5 -> 2
  EXPECT_EQ(counts[4], 1);  // 3.5 -> 4
  EXPECT_EQ(holoscene::stereo::max_finite(d.data(), H, W), *std::max_element(d.begin() + 2, d.end()));
}

TEST(GroundKernels, LabelsAndInliersOfAPlaneWithAnObstacle) {
  const int H = 40, W = 10;
  const double slope = 0.5, intercept = -5.0, horizon = 10.0;  // d = 0.5 v - 5
  std::vector<float> d(size_t(H) * W);
  for (int v = 0; v < H; ++v)
    for (int x = 0; x < W; ++x) d[size_t(v) * W + x] = float(slope * v + intercept);
  for (int v = 20; v < 25; ++v) d[size_t(v) * W + 3] = 20.0f;  // an obstacle column, closer than the road
  d[size_t(30) * W + 5] = NAN;
  std::vector<uint8_t> lab(d.size());
  holoscene::stereo::label_ground_pixels(d.data(), H, W, slope, intercept, horizon, 1.0, lab.data());
  for (int v = 0; v < H; ++v)
    for (int x = 0; x < W; ++x) {
      const uint8_t want = (v == 30 && x == 5) ? 0 : (v < horizon || (x == 3 && v >= 20 && v < 25)) ? 2 : 1;
      EXPECT_EQ(lab[size_t(v) * W + x], want) << v << "," << x;
    }
  const auto c = holoscene::stereo::count_ground_inliers(d.data(), H, W, slope, intercept, horizon, 1.0);
  EXPECT_EQ(c.below, int64_t(30 * W - 1));
  EXPECT_EQ(c.inliers, int64_t(30 * W - 1 - 5));
}
