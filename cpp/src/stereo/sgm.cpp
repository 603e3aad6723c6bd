// Semi-Global Matching pipeline (public API in holoscene/stereo/sgm.hpp).
#include "holoscene/stereo/sgm.hpp"

#include <omp.h>

#include <algorithm>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "holoscene/core/threads.hpp"
#include "sgm_kernels.hpp"

namespace holoscene::stereo {

namespace {

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument(msg); }

std::string mat_desc(const cv::Mat& m) {
  std::ostringstream s;
  s << m.rows << "x" << m.cols << " with " << m.channels() << " channel(s) of depth " << m.depth();
  return s.str();
}

cv::Mat to_grey(const cv::Mat& m, const char* name) {
  if (m.empty()) bad(std::string(name) + " must not be empty");
  if (m.depth() != CV_8U) bad(std::string(name) + " must be 8-bit (CV_8U), got " + mat_desc(m));
  if (m.channels() == 1) return m.isContinuous() ? m : m.clone();
  if (m.channels() == 3) {
    cv::Mat g;
    cv::cvtColor(m, g, cv::COLOR_RGB2GRAY);
    return g;
  }
  bad(std::string(name) + " must have 1 or 3 channels, got " + mat_desc(m));
}

}  // namespace

void SGMParams::validate(int width) const {
  auto num = [](auto v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  if (max_disparity <= 0) bad("max_disparity must be positive, got " + num(max_disparity));
  if (width > 0 && max_disparity > width)
    bad("max_disparity must be at most the image width " + num(width) + ", got " + num(max_disparity));
  if (min_disparity >= max_disparity)
    bad("min_disparity must be smaller than max_disparity " + num(max_disparity) + ", got " + num(min_disparity));
  if (long(max_disparity) - long(min_disparity) > 32768)
    bad("max_disparity - min_disparity must be at most 32768, got " +
        num(long(max_disparity) - long(min_disparity)));
  if (paths != 4 && paths != 8) bad("paths must be 4 or 8, got " + num(paths));
  if (p1 < 1) bad("p1 must be at least 1, got " + num(p1));
  if (p2 <= p1) bad("p2 must be larger than p1 " + num(p1) + ", got " + num(p2));
  if (p2 > 4000) bad("p2 must be at most 4000, got " + num(p2));
  if (!(p2_gamma == p2_gamma)) bad("p2_gamma must not be NaN");
  if (census_width < 1 || census_width % 2 == 0 || census_width > 15)
    bad("census_width must be odd and in [1, 15], got " + num(census_width));
  if (census_height < 1 || census_height % 2 == 0 || census_height > 15)
    bad("census_height must be odd and in [1, 15], got " + num(census_height));
  if (census_width * census_height - 1 > 64 || census_width * census_height < 2)
    bad("census_width * census_height - 1 must be in [1, 64], got " + num(census_width) + " x " +
        num(census_height));
  if (uniqueness < 0 || uniqueness > 99) bad("uniqueness must be in [0, 99] (percent), got " + num(uniqueness));
  if (median != 0 && median != 1 && median != 3 && median != 5) bad("median must be 0, 3 or 5, got " + num(median));
  if (speckle_size < 0) bad("speckle_size must be >= 0, got " + num(speckle_size));
  if (!(speckle_range >= 0.f)) bad("speckle_range must be >= 0, got " + num(speckle_range));
}

/// Buffers of one computation, kept by an SGM object so repeated calls do not fault in fresh pages.
struct SGM::Workspace {
  std::vector<uint64_t> cl, cr;
  std::vector<int16_t> S;
};

namespace {

template <class T>
T* sized(std::vector<T>& v, size_t n) {
  if (v.size() < n) {
    v.clear();
    v.shrink_to_fit();
    v.resize(n);
  }
  return v.data();
}

cv::Mat run(const cv::Mat& left_in, const cv::Mat& right_in, const SGMParams& params, SGM::Workspace& ws) {
  if (left_in.empty()) bad("left must not be empty");
  if (right_in.empty()) bad("right must not be empty");
  if (left_in.size() != right_in.size() || left_in.channels() != right_in.channels())
    bad("left and right must have the same size and channels, got " + mat_desc(left_in) + " and " +
        mat_desc(right_in));
  const cv::Mat left = to_grey(left_in, "left"), right = to_grey(right_in, "right");
  const int W = left.cols, H = left.rows;
  params.validate(W);
  const int D = params.max_disparity - params.min_disparity;
  const size_t npix = size_t(W) * H;

  uint64_t* cl = sized(ws.cl, npix);
  uint64_t* cr = sized(ws.cr, npix);

  const detail::Penalties pen = detail::make_penalties(params.p1, params.p2, params.p2_gamma);
  const unsigned mask = params.paths == 8 ? detail::kMask8 : detail::kMask4;
  detail::WtaParams wp;
  wp.dmin = params.min_disparity;
  wp.uniqueness = params.uniqueness;
  wp.lr_max_diff = params.lr_max_diff;
  wp.subpixel = params.subpixel;

  cv::Mat disp(H, W, CV_32F);
  // S holds one pass's sums until the other pass reaches the row; the matching costs are recomputed per
  // row from the census images (in cache) instead of being stored: the volume traffic is the bottleneck.
  int16_t* S = sized(ws.S, npix * D);
  const size_t rs = size_t(W) * D;
  const uint8_t* img = left.ptr<uint8_t>();
  const int max_cost = params.census_width * params.census_height - 1;
  const int dmin = params.min_disparity;
  detail::PassState fwd = detail::make_census_pass(cl, cr, dmin, img, W, H, D, pen, +1, mask & 0xFu, max_cost);
  detail::PassState bwd = detail::make_census_pass(cl, cr, dmin, img, W, H, D, pen, -1, (mask >> 4) & 0xFu, max_cost);
  std::vector<int16_t> work0(3 * size_t(W)), work1(3 * size_t(W));
  std::vector<int16_t> row0(rs), row1(rs);
  // first visit of a row: sums into a cached row, streamed to S; second visit: S + sums -> WTA
  auto store = [&](detail::PassState& st, int y, int16_t* row) {
    detail::pass_row(st, y, nullptr, row);
    detail::stream_copy(row, S + y * rs, rs);
  };
  auto finish = [&](detail::PassState& st, int y, int16_t* row, int16_t* work) {
    detail::pass_row(st, y, S + y * rs, row);
    detail::wta_row(row, W, D, wp, disp.ptr<float>(y), work);
  };

  const uint8_t* rimg = right.ptr<uint8_t>();
  auto census_rows = [&](int y0, int y1) {
    detail::census_rows(img, W, H, params.census_width, params.census_height, y0, y1, cl);
    detail::census_rows(rimg, W, H, params.census_width, params.census_height, y0, y1, cr);
  };
  float* d = disp.ptr<float>();
  std::vector<float> med(params.median >= 3 ? npix : 0);
  auto median_rows = [&](int y0, int y1) {
    if (params.median >= 3) detail::median_rows(d, med.data(), W, H, params.median, nullptr, y0, y1);
  };
  auto median_back = [&](int y0, int y1) {
    if (params.median >= 3) std::copy(med.begin() + size_t(y0) * W, med.begin() + size_t(y1) * W, d + size_t(y0) * W);
  };
  const bool speckles = params.speckle_size > 0;
  std::unique_ptr<detail::SpeckleLabels> sl;
  if (speckles) sl = std::make_unique<detail::SpeckleLabels>(d, W, H, params.speckle_range);

  // Everything up to the speckle filter runs in one parallel region of (at most) two threads, so that a
  // loaded machine has few thread wake-ups to schedule. Phase 1: thread 0 computes the census of the top
  // half and runs the forward pass over it (storing its sums in S); thread 1 does the same for the bottom
  // half with the backward pass. Phase 2: each pass continues into the other half, adds the stored sums
  // and runs the winner-take-all, so S is written once and read once. Phase 3: median of each half.
  const int threads = std::min(2, holoscene::get_num_threads());
  const int mid = H / 2;
  auto serial = [&] {
    census_rows(0, H);
    for (int y = 0; y < H; ++y) store(fwd, y, row0.data());
    detail::stream_fence();
    for (int y = H - 1; y >= 0; --y) finish(bwd, y, row0.data(), work0.data());
    median_rows(0, H);
    median_back(0, H);
    if (speckles) {
      sl->label_rows(0, H);
      sl->apply_rows(0, H, params.speckle_size);
    }
  };
  if (threads < 2 || H < 2) {
    serial();
  } else {
#pragma omp parallel num_threads(2)
    {
      const int tid = omp_get_thread_num();
      if (omp_get_num_threads() < 2) {
        if (tid == 0) serial();
      } else {
        if (tid == 0) {
          census_rows(0, mid);
          for (int y = 0; y < mid; ++y) store(fwd, y, row0.data());
        } else {
          census_rows(mid, H);
          for (int y = H - 1; y >= mid; --y) store(bwd, y, row1.data());
        }
        detail::stream_fence();
#pragma omp barrier
        if (tid == 0)
          for (int y = mid; y < H; ++y) finish(fwd, y, row0.data(), work0.data());
        else
          for (int y = mid - 1; y >= 0; --y) finish(bwd, y, row1.data(), work1.data());
#pragma omp barrier
        if (tid == 0)
          median_rows(0, mid);
        else
          median_rows(mid, H);
#pragma omp barrier
        if (tid == 0)
          median_back(0, mid);
        else
          median_back(mid, H);
        if (speckles) {
          // Speckles: label each half, join the components across the seam, invalidate the small ones.
#pragma omp barrier
          sl->label_rows(tid == 0 ? 0 : mid, tid == 0 ? mid : H);
#pragma omp barrier
          if (tid == 0) sl->merge_seam(mid);
#pragma omp barrier
          sl->apply_rows(tid == 0 ? 0 : mid, tid == 0 ? mid : H, params.speckle_size);
        }
      }
    }
  }

  if (params.fill) detail::fill_holes(d, W, H, float(params.min_disparity));
  return disp;
}

}  // namespace

cv::Mat compute_disparity(const cv::Mat& left, const cv::Mat& right, const SGMParams& params) {
  SGM::Workspace ws;
  return run(left, right, params, ws);
}

SGM::SGM(const SGMParams& params) : params_(params), ws_(std::make_unique<Workspace>()) { params_.validate(0); }

SGM::~SGM() = default;

cv::Mat SGM::compute(const cv::Mat& left, const cv::Mat& right) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return run(left, right, params_, *ws_);
}

}  // namespace holoscene::stereo
