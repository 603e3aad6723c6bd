#pragma once
// Internal kernels of Semi-Global Matching (tested one by one in tests/cpp/test_stereo.cpp), one file each:
// sgm_cpu.cpp (CPU features), sgm_census.cpp (census, Hamming cost), sgm_aggregate.cpp (penalties, portable
// path aggregation and its dispatch), sgm_aggregate_avx512.cpp (AVX-512BW aggregation, fused with the WTA),
// sgm_wta.cpp (winner-take-all, uniqueness, left-right), sgm_postprocess.cpp (speckles, median, filling).
// ISA attributes: sgm_simd.hpp; AVX-512 WTA steps shared by two files: sgm_wta_avx512.hpp.
#include <cstddef>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

// x86 builds carry SSE2, AVX2 and AVX-512 kernels picked at run time. Other CPUs use the portable
// (auto-vectorised) kernels only, and so does a HOLOSCENE_PORTABLE build, which tests that configuration
// on x86 (make test builds and runs the C++ tests that way too).
#if (defined(__x86_64__) || defined(__i386__)) && !defined(HOLOSCENE_PORTABLE)
#define HOLOSCENE_X86_KERNELS 1
#else
#define HOLOSCENE_X86_KERNELS 0
#endif

namespace holoscene::stereo::detail {

/// Whether this CPU runs the AVX2 (+BMI) and the AVX-512 (F, BW, VL) kernels; always false in a build
/// without the x86 kernels.
bool cpu_has_avx2();
bool cpu_has_avx512();

/// Census transform with a win_w x win_h window (odd sizes, border replicated). The i-th neighbour in raster
/// order (centre excluded) sets bit (n - 1 - i), n = win_w * win_h - 1, when it is darker than the centre.
void census(const uint8_t* img, int width, int height, int win_w, int win_h, uint64_t* out);

/// census() restricted to the output rows [y0, y1) (single-threaded).
void census_rows(const uint8_t* img, int width, int height, int win_w, int win_h, int y0, int y1, uint64_t* out);

/// Hamming matching cost: cost[(y * W + x) * D + k] = popcount(cl(x, y) ^ cr(clamp(x - (dmin + k)), y)).
void hamming_cost(const uint64_t* cl, const uint64_t* cr, int width, int height, int dmin, int ndisp,
                  uint8_t* cost);

/// Path penalties. P2 used at pixel p along path r: p2_table[|I(p) - I(p - r)|].
struct Penalties {
  int16_t p1 = 7;
  int16_t p2_table[256];
};
Penalties make_penalties(int p1, int p2, float p2_gamma);

/// Path directions r = (dx, dy) (the predecessor of p is p - r). 0..3 run top-down (forward pass),
/// 4..7 bottom-up (backward pass).
constexpr int kDirDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDirDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
/// Direction masks of the 8- and 4-path variants.
constexpr unsigned kMask8 = 0xFFu;
constexpr unsigned kMask4 = (1u << 0) | (1u << 2) | (1u << 4) | (1u << 6);

/// Sentinel stored beyond both ends of every path-cost vector.
constexpr int16_t kBig = 0x3FFF;

/// Aggregated cost S = sum over the directions in dir_mask of L_r (int16, layout like the cost volume).
/// Single-threaded reference entry point of the optimised kernels (the same code compute uses).
/// max_cost: largest value in the cost volume (decides whether path costs fit in 8 bits).
std::vector<int16_t> aggregate(const uint8_t* cost, const uint8_t* img, int width, int height, int ndisp,
                               const Penalties& pen, unsigned dir_mask, int max_cost = 64,
                               bool allow_avx512 = true);

/// State of one aggregation pass (4 directions sharing a scan order): sign +1 = top-down, left to right;
/// -1 = bottom-up, right to left. Local direction bits: 0 horizontal (s, 0), 1 diagonal (s, s),
/// 2 vertical (0, s), 3 anti-diagonal (-s, s).
/// Path costs are bounded by max_cost + max P2, so when p1 + max P2 + max_cost <= 255 they are kept in
/// uint8 (twice the SIMD width, exact: no intermediate exceeds 255), else in int16.
struct PassState {
  const uint8_t* cost;                 // cost volume, or null: costs from the census images row by row
  const uint64_t* census_left = nullptr;
  const uint64_t* census_right = nullptr;
  int dmin = 0;
  std::vector<uint64_t> rev;           // W + D (census mode)
  std::vector<uint8_t> costrow;        // W * D (census mode)
  const uint8_t* img;
  int W, H, D, Ds, sign;
  unsigned mask;
  Penalties pen;
  bool narrow;                        // uint8 path costs
  std::vector<int16_t> rowbuf[3][2];  // [diag, vert, anti][prev/cur] : W * Ds (int16 variant)
  std::vector<uint8_t> rowbuf8[3][2]; // same, uint8 variant
  std::vector<int16_t> rowmin[3][2];  // W
  std::vector<int16_t> hbuf[2];       // Ds
  std::vector<uint8_t> hbuf8[2];      // Ds
  std::vector<int16_t> zeros;         // Ds zeros: predecessor of a path's first pixel
  std::vector<uint8_t> zeros8;
  int cur = 0;
  bool started = false;
  bool disable_avx512 = false;        // tests: force the auto-vectorised kernel
  const uint8_t* cost_row = nullptr;  // if set: the matching costs of the next row (a split pass shares them)

  PassState(const uint8_t* cost_, const uint8_t* img_, int W_, int H_, int D_, const Penalties& pen_, int sign_,
            unsigned mask_, int max_cost) {
    reset(cost_, img_, W_, H_, D_, pen_, sign_, mask_, max_cost);
  }
  /// Re-initialises the state as the constructor does, keeping the buffers' memory (no fresh pages).
  void reset(const uint8_t* cost_, const uint8_t* img_, int W_, int H_, int D_, const Penalties& pen_, int sign_,
             unsigned mask_, int max_cost) {
    cost = cost_, img = img_, W = W_, H = H_, D = D_, Ds = D_ + 2, sign = sign_, mask = mask_, pen = pen_;
    census_left = census_right = nullptr;
    dmin = 0;
    cur = 0;
    started = false;
    disable_avx512 = false;
    cost_row = nullptr;
    int p2max = 0;
    for (int g = 0; g < 256; ++g) p2max = p2max > pen.p2_table[g] ? p2max : pen.p2_table[g];
    narrow = pen.p1 + p2max + max_cost <= 255;
    const uint8_t big8 = uint8_t(255 - pen.p1);  // >= every real path cost, and big8 + p1 <= 255
    for (int k = 0; k < 3; ++k)
      if (mask & (2u << k))
        for (int b = 0; b < 2; ++b) {
          if (narrow)
            rowbuf8[k][b].assign(std::size_t(W) * Ds, big8);
          else
            rowbuf[k][b].assign(std::size_t(W) * Ds, kBig);
          rowmin[k][b].assign(W, 0);
        }
    zeros.assign(Ds, 0);
    zeros8.assign(Ds, 0);
    for (int b = 0; b < 2; ++b) {
      if (narrow)
        hbuf8[b].assign(Ds, big8);
      else
        hbuf[b].assign(Ds, kBig);
    }
  }
};

/// Census mode: costs of each row are computed from the census images when the row is aggregated.
inline void reset_census_pass(PassState& st, const uint64_t* cl, const uint64_t* cr, int dmin, const uint8_t* img,
                              int W, int H, int D, const Penalties& pen, int sign, unsigned mask, int max_cost) {
  st.reset(nullptr, img, W, H, D, pen, sign, mask, max_cost);
  st.census_left = cl;
  st.census_right = cr;
  st.dmin = dmin;
  st.rev.assign(std::size_t(W) + D, 0);
  st.costrow.assign(std::size_t(W) * D, 0);
}

inline PassState make_census_pass(const uint64_t* cl, const uint64_t* cr, int dmin, const uint8_t* img, int W,
                                  int H, int D, const Penalties& pen, int sign, unsigned mask, int max_cost) {
  PassState st(nullptr, img, W, H, D, pen, sign, mask, max_cost);
  st.census_left = cl;
  st.census_right = cr;
  st.dmin = dmin;
  st.rev.assign(std::size_t(W) + D, 0);
  st.costrow.assign(std::size_t(W) * D, 0);
  return st;
}

/// Matching costs of row y (W * D): st.cost_row if set, the cost volume's row, or computed from the census images
/// into st.costrow.
const uint8_t* row_costs(PassState& st, int y);

/// How many pixels ahead (in scan order) the aggregation kernels prefetch the other pass's sums.
constexpr int kPrefetchPixels = 12;
/// For D > 64 the AVX-512 kernels prefetch a fixed distance ahead instead (bytes of the other pass's sums).
constexpr int kPrefetchBytesWide = 3072;

/// Aggregates row y (rows must come in the pass's order): sout = sum of the pass's directions, plus sin
/// when sin is not null (sin may equal sout). Both W * D.
void pass_row(PassState& st, int y, const int16_t* sin, int16_t* sout);

/// AVX-512BW kernel for uint8 path costs in the 8- and 4-path modes; returns false (nothing done) when it
/// does not apply (CPU, variant, mask or disable_avx512), then pass_row uses the portable kernel.
bool pass_row_u8_avx512(PassState& st, int y, const uint8_t* crow, const int16_t* sin, int16_t* sout);

/// pass_row(st, y, sin, dst) (sin: null or a cached row, not dst) written with non-temporal stores straight
/// into dst (a row of the big volume, no cached copy). Returns false, doing nothing, when the AVX-512 uint8
/// kernel does not apply or dst is not 64-byte aligned or D % 32 != 0; then use pass_row into a cached row and
/// stream_copy. Call stream_fence() before another thread reads dst.
bool pass_row_stream(PassState& st, int y, int16_t* dst, const int16_t* sin = nullptr);

/// Copies n int16 to dst with non-temporal stores (no read-for-ownership of the big volume).
void stream_copy(const int16_t* src, int16_t* dst, std::size_t n);
/// Orders the non-temporal stores before what follows (call before another thread reads them).
void stream_fence();

/// Winner-take-all parameters.
struct WtaParams;
/// Padding (int16) around each of the three work arrays of pass_row_wta.
constexpr int kWtaPad = 64;
/// pass_row(st, y, sin, row) then wta_row(row, ...) fused: the sums are consumed per pixel (in registers for
/// D <= 64, else from a one-pixel scratch; no row written); same disparities as wta_row, any D. work: at least
/// wta_work_size(W, D) int16. Returns false, doing nothing, when the AVX-512 uint8 kernel does not apply.
bool pass_row_wta(PassState& st, int y, const int16_t* sin, const WtaParams& p, float* disp, int16_t* work);
/// int16 work space of pass_row_wta: three padded arrays of W, then a 64-byte aligned pixel scratch of D.
inline std::size_t wta_work_size(int W, int D) {
  return 4 * (std::size_t(W) + kWtaPad) + std::size_t(D) + 2 * kWtaPad;
}

/// Hamming costs of one row: cost[x * D + k] = popcount(cl[x] ^ rev[W - 1 - x + k]).
void hamming_row(const uint64_t* cl, const uint64_t* rev, int width, int ndisp, uint8_t* cost);
/// hamming_cost() of one row (cl, cr: that row of the census images); rev: width + ndisp scratch words.
void hamming_cost_row(const uint64_t* cl, const uint64_t* cr, int width, int dmin, int ndisp, uint64_t* rev,
                      uint8_t* cost);

/// Winner-take-all parameters.
struct WtaParams {
  int dmin = 0;
  int uniqueness = 0;   // percent, 0 = off
  int lr_max_diff = -1; // < 0: off
  bool subpixel = true;
  // with lr_max_diff >= 0: this row of the weak disparities, for support_rows: those rejected by the
  // uniqueness check or by the left-right check, but by no more than one pixel over its tolerance (NaN at every
  // other pixel); nullptr: not kept
  float* weak = nullptr;
};

/// Winner-take-all over one row of aggregated costs S (W * D): writes W disparities (NaN = invalid).
/// work must hold at least 3 * W int16. Dispatches to the AVX2 or the scalar variant (identical results).
void wta_row(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work);
#if HOLOSCENE_X86_KERNELS
/// AVX2 and AVX-512 variants of wta_row (callable only on CPUs that have the instructions).
void wta_row_avx2(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work);
void wta_row_avx512(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work);
#endif
/// Scalar reference variant of wta_row.
void wta_row_scalar(const int16_t* S, int width, int ndisp, const WtaParams& p, float* disp, int16_t* work);

/// Parabola through (-1, c0), (0, c1), (1, c2): offset of its minimum, in [-0.5, 0.5] when c1 is the
/// smallest of the three (0 if the parabola is degenerate).
inline float parabola_offset(int c0, int c1, int c2) {
  const int denom = c0 + c2 - 2 * c1;
  if (denom <= 0) return 0.f;
  return float(c0 - c2) / float(2 * denom);
}

/// Connected-component labelling behind filter_speckles, splittable into row bands labelled in parallel:
/// label_rows on disjoint bands, then merge_seam at every band boundary (serial), then apply_rows.
struct SpeckleLabels {
  float* disp;
  int width, height;
  float max_diff;
  std::unique_ptr<int32_t[]> own;
  int32_t *label, *size, *parent;  // label: run id (index of the run's first pixel) or -1
  /// storage: 3 * width * height int32 kept by the caller (reused across calls), or null: allocated here.
  SpeckleLabels(float* disp, int width, int height, float max_diff, int32_t* storage = nullptr);
  void label_rows(int y0, int y1);
  void merge_seam(int y);  // joins the components of rows y - 1 and y
  int32_t root(int32_t id) const;
  void apply_rows(int y0, int y1, int max_size) const;
};

/// Invalidates (NaN) 4-connected regions smaller than max_size pixels whose neighbours differ by <= max_diff.
void filter_speckles(float* disp, int width, int height, int max_size, float max_diff);

/// NaN-aware median (ksize 3 or 5) over the valid pixels of the window; applied only where apply(x, y)
/// (mask, may be null = everywhere) and the pixel is valid.
void median_valid(float* disp, int width, int height, int ksize, const uint8_t* mask);
/// Left-right support, rows [y0, y1): a pixel with a weak disparity (finite in weak) takes it in disp when at
/// least min_support of its 8 neighbours passed every check (finite in disp, NaN in weak) within 1 px of it.
/// Reads disp only at pixels it does not write, so row bands may run in parallel.
void support_rows(float* disp, const float* weak, int width, int height, int min_support, int y0, int y1);

/// median_valid() of the rows [y0, y1), reading disp and writing out (single-threaded, out != disp).
void median_rows(const float* disp, float* out, int width, int height, int ksize, const uint8_t* mask, int y0,
                 int y1);

/// Stages of fill_holes, for two threads: mark_rows (bands) | prepare (one thread) | scan(true) and
/// scan(false) (one each) | combine_rows (bands) | sweep (one thread, only if unreached) |
/// median_rows_filled (bands, into dst) ; '|' = barrier. Skip everything after prepare() when !active().
struct FillState {
  float* disp;
  int width, height;
  float fallback;
  std::vector<uint8_t> hole;
  std::vector<int32_t> row_start;  // index of each row's first hole
  std::vector<float> near;         // 8 per hole
  std::vector<float> out;          // median result when dst is null (fill_holes copies it back)
  float* dst = nullptr;            // median result (all pixels), if set
  std::atomic<bool> unreached{false};  // some hole saw no valid pixel along the 8 directions
  std::size_t holes = 0;
  FillState(float* disp, int width, int height, float fallback);
  void mark_rows(int y0, int y1);
  void prepare();
  bool active() const;
  void scan(bool down);
  void combine_rows(int y0, int y1);
  void sweep();
  void median_rows_filled(int y0, int y1);
  void copy_back_rows(int y0, int y1);
};

/// Fills every NaN pixel (second-lowest of the nearest valid disparities along 8 directions), then
/// smooths the filled pixels with a median. Pixels stay NaN only if the whole image is invalid; then they
/// take fallback.
void fill_holes(float* disp, int width, int height, float fallback);

}  // namespace holoscene::stereo::detail
