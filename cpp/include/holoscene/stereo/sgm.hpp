#pragma once
/// @file sgm.hpp
/// Semi-Global Matching (Hirschmueller 2008) stereo disparity: census transform, Hamming matching cost,
/// 4- or 8-path aggregation with intensity-adaptive P2, winner-take-all, parabola subpixel refinement,
/// left-right consistency (with neighbour support) and uniqueness checks, speckle removal, median filter and
/// optional hole filling.

#include <memory>
#include <mutex>

#include <opencv2/core.hpp>

namespace holoscene::stereo {

/// The fields of SGMParams, X(type, name, default), in declaration order: the one list that the struct, the
/// Python binding (its attributes and SGMParams.fields()) and the Python SGMConfig are generated from or
/// checked against.
#define HOLOSCENE_SGM_PARAM_FIELDS(X)                                                                             \
  /* Smallest disparity searched (any integer, may be negative). */                                              \
  X(int, min_disparity, 0)                                                                                        \
  /* One past the largest disparity searched; 0 < max_disparity <= image width, > min_disparity. */              \
  X(int, max_disparity, 128)                                                                                      \
  /* Number of aggregation paths: 4 (horizontal + vertical) or 8 (plus the diagonals). */                        \
  X(int, paths, 8)                                                                                                \
  /* Penalty for a disparity change of +-1 between neighbours along a path (1 <= p1 < p2). */                    \
  X(int, p1, 12)                                                                                                  \
  /* Penalty for a larger disparity jump (p1 < p2 <= 4000); adapted to the intensity gradient, see p2_gamma. */  \
  X(int, p2, 90)                                                                                                  \
  /* Gradient adaptation of P2: P2' = max(p1 + 1, round(p2 * g / (g + |I(p) - I(p - r)|))), g = p2_gamma. */     \
  /* p2_gamma <= 0 disables the adaptation (P2' = p2). */                                                         \
  X(float, p2_gamma, 10.f)                                                                                        \
  /* Census window width (odd, >= 1); census_width * census_height - 1 <= 64. */                                 \
  X(int, census_width, 9)                                                                                         \
  /* Census window height (odd, >= 1). */                                                                         \
  X(int, census_height, 7)                                                                                        \
  /* Uniqueness margin in percent (0..99): the best aggregated cost must be lower than every cost at a */        \
  /* disparity more than 1 away by this margin, else the pixel is invalid. 0 disables the check. */               \
  X(int, uniqueness, 5)                                                                                           \
  /* Left-right consistency: maximal difference (pixels) between the left and the right disparity; */            \
  /* a negative value disables the check. */                                                                      \
  X(int, lr_max_diff, 1)                                                                                          \
  /* Parabola subpixel refinement of the winner-take-all disparity. */                                            \
  X(bool, subpixel, true)                                                                                         \
  /* Median filter size applied to the valid disparities (0 = off, 3 or 5). */                                    \
  X(int, median, 3)                                                                                               \
  /* Connected regions (4-connected, neighbours differing by <= speckle_range) smaller than this many */          \
  /* pixels are invalidated. 0 disables speckle removal. */                                                       \
  X(int, speckle_size, 100)                                                                                       \
  /* Maximal disparity difference between neighbours of one speckle region. */                                    \
  X(float, speckle_range, 1.f)                                                                                    \
  /* Fill invalid pixels so that the output is dense: each hole takes the second-lowest (background) */           \
  /* of the nearest valid disparities found along 8 directions, then a median smooths the filled pixels. */       \
  X(bool, fill, false)                                                                                            \
  /* Neighbour support: a pixel rejected by the uniqueness check or by the left-right check, but by no more */   \
  /* than one pixel over lr_max_diff, is kept when at least this many of its 8 neighbours passed every check */   \
  /* with a disparity within 1 px of its own (before the median). 0 disables; needs lr_max_diff >= 0; <= 8. */  \
  X(int, lr_support, 7)

/// Parameters of Semi-Global Matching. Disparities searched: min_disparity <= d < max_disparity.
/// A left pixel (x, y) with disparity d matches the right pixel (x - d, y).
/// The fields and their meaning: HOLOSCENE_SGM_PARAM_FIELDS above.
struct SGMParams {
#define HOLOSCENE_SGM_DECLARE_FIELD(type, name, value) type name = value;
  HOLOSCENE_SGM_PARAM_FIELDS(HOLOSCENE_SGM_DECLARE_FIELD)
#undef HOLOSCENE_SGM_DECLARE_FIELD

  /// Throws std::invalid_argument naming the parameter and the value received, for an image of `width`
  /// columns (pass width <= 0 to skip the checks that need the image).
  void validate(int width) const;
};

/// Computes the disparity of `left` against `right` (both CV_8UC1 or both CV_8UC3 (RGB order), same size).
/// Returns a CV_32FC1 image of the size of `left`; invalid pixels are NaN.
/// Threads (holoscene::get_num_threads()): 1; 2 (the forward and the backward aggregation pass, SGM's two
/// independent tasks); 4 (each pass split by direction into two stage threads); 8 paths and 8+ threads: 8
/// (four stages per pass). Census is split between all workers; median, speckles and filling between two.
/// Results do not depend on the thread count. Throws std::invalid_argument on bad input.
cv::Mat compute_disparity(const cv::Mat& left, const cv::Mat& right, const SGMParams& params);

/// Semi-Global Matching stereo matcher holding its parameters and its working buffers (reused between
/// calls of one image size, which saves page faults on video). compute() is thread-safe (serialised).
class SGM {
 public:
  /// Creates a matcher; throws std::invalid_argument if the parameters are invalid.
  explicit SGM(const SGMParams& params = SGMParams());
  ~SGM();
  SGM(const SGM&) = delete;
  SGM& operator=(const SGM&) = delete;
  /// The parameters in use.
  const SGMParams& params() const { return params_; }
  /// Disparity of `left` against `right`; see compute_disparity().
  cv::Mat compute(const cv::Mat& left, const cv::Mat& right) const;

  /// Working buffers (internal).
  struct Workspace;

 private:
  SGMParams params_;
  std::unique_ptr<Workspace> ws_;
  mutable std::mutex mutex_;
};

}  // namespace holoscene::stereo
