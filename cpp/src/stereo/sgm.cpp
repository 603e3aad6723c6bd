// Semi-Global Matching pipeline (public API in holoscene/stereo/sgm.hpp).
#include "holoscene/stereo/sgm.hpp"

#include <algorithm>
#include <exception>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "../core/barrier.hpp"
#include "../core/format.hpp"
#include "holoscene/core/memory.hpp"
#include "holoscene/core/threads.hpp"
#include "sgm_kernels.hpp"
#include "sgm_stages.hpp"

namespace holoscene::stereo {

namespace {

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument(msg); }

using holoscene::detail::format_number;

/// "(rows, cols)" or "(rows, cols, channels)": the shape of the numpy array the Python caller passed.
std::string mat_shape(const cv::Mat& m) {
  std::ostringstream s;
  s << "(" << m.rows << ", " << m.cols;
  if (m.channels() > 1) s << ", " << m.channels();
  s << ")";
  return s.str();
}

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

/// The one parameter check that needs the image (the others run once, in SGMParams::validate(0)).
void validate_width(const SGMParams& p, int width) {
  if (width > 0 && p.max_disparity > width)
    bad("max_disparity must be at most the image width " + format_number(width) + ", got " +
        format_number(p.max_disparity));
}

}  // namespace

void SGMParams::validate(int width) const {
  if (max_disparity <= 0) bad("max_disparity must be positive, got " + format_number(max_disparity));
  validate_width(*this, width);
  if (min_disparity >= max_disparity)
    bad("min_disparity must be smaller than max_disparity " + format_number(max_disparity) + ", got " +
        format_number(min_disparity));
  if (long(max_disparity) - long(min_disparity) > 32768)
    bad("max_disparity - min_disparity must be at most 32768, got " +
        format_number(long(max_disparity) - long(min_disparity)));
  if (paths != 4 && paths != 8) bad("paths must be 4 or 8, got " + format_number(paths));
  if (p1 < 1) bad("p1 must be at least 1, got " + format_number(p1));
  if (p2 <= p1) bad("p2 must be larger than p1 " + format_number(p1) + ", got " + format_number(p2));
  if (p2 > 4000) bad("p2 must be at most 4000, got " + format_number(p2));
  if (!(p2_gamma == p2_gamma)) bad("p2_gamma must not be NaN");
  if (census_width < 1 || census_width % 2 == 0 || census_width > 15)
    bad("census_width must be odd and in [1, 15], got " + format_number(census_width));
  if (census_height < 1 || census_height % 2 == 0 || census_height > 15)
    bad("census_height must be odd and in [1, 15], got " + format_number(census_height));
  if (census_width * census_height - 1 > 64 || census_width * census_height < 2)
    bad("census_width * census_height - 1 must be in [1, 64], got " + format_number(census_width) + " x " +
        format_number(census_height));
  if (uniqueness < 0 || uniqueness > 99)
    bad("uniqueness must be in [0, 99] (percent), got " + format_number(uniqueness));
  if (median != 0 && median != 3 && median != 5)
    bad("median must be 0, 3 or 5, got " + format_number(median));
  if (speckle_size < 0) bad("speckle_size must be >= 0, got " + format_number(speckle_size));
  if (!(speckle_range >= 0.f)) bad("speckle_range must be >= 0, got " + format_number(speckle_range, 7));
  if (lr_support < 0 || lr_support > 8) bad("lr_support must be in [0, 8], got " + format_number(lr_support));
}

/// Buffers of one computation, kept by an SGM object so repeated calls do not fault in fresh pages.
struct SGM::Workspace {
  std::vector<uint64_t> cl, cr;
  std::vector<int16_t> S;
  std::vector<int32_t> speckle;  // SpeckleLabels storage
  std::vector<float> weak;       // weak disparities of the neighbour support (lr_support)
  cv::Mat wta;                   // winner-take-all output when it is not the result (median on)
  std::unique_ptr<detail::PassState> fwd, bwd;
  std::vector<int16_t> row0, row1, work0, work1;
  // passes split by direction (4 or 8 threads): one state per stage, ring of row slots (sums, costs)
  std::vector<std::unique_ptr<detail::PassState>> stage_state[2];
  std::vector<int16_t> ring_sums[2];
  std::vector<uint8_t> ring_costs[2];
  std::vector<uint64_t> ring_rev[2];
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
    bad("left and right must have the same shape, got " + mat_shape(left_in) + " and " + mat_shape(right_in));
  const cv::Mat left = to_grey(left_in, "left"), right = to_grey(right_in, "right");
  const int W = left.cols, H = left.rows;
  validate_width(params, W);  // the rest was checked once (SGM's constructor, compute_disparity)
  const int D = params.max_disparity - params.min_disparity;
  const size_t npix = size_t(W) * H;
  // the path sums S (2 bytes per pixel and disparity) + the census images: checked before allocating
  check_memory("SGM of " + format_number(W) + " x " + format_number(H) + " pixels x " + format_number(D) +
                   " disparities (max_disparity - min_disparity)",
               double(npix) * D * 2.0 + double(npix) * 16.0);

  uint64_t* cl = sized(ws.cl, npix);
  uint64_t* cr = sized(ws.cr, npix);

  const detail::Penalties pen = detail::make_penalties(params.p1, params.p2, params.p2_gamma);
  const unsigned mask = params.paths == 8 ? detail::kMask8 : detail::kMask4;
  detail::WtaParams wp;
  wp.dmin = params.min_disparity;
  wp.uniqueness = params.uniqueness;
  wp.lr_max_diff = params.lr_max_diff;
  wp.subpixel = params.subpixel;
  // neighbour support: the WTA keeps the weak disparities (not unique, or 1 px over the LR tolerance) in `weak`
  float* weak = params.lr_support > 0 && params.lr_max_diff >= 0 ? sized(ws.weak, size_t(W) * H) : nullptr;
  auto row_params = [&](int y) {
    detail::WtaParams r = wp;
    r.weak = weak ? weak + size_t(y) * W : nullptr;
    return r;
  };

  // the WTA output is an intermediate when the median follows: kept in the workspace (no fresh pages)
  const bool median = params.median >= 3;
  cv::Mat wta_out;
  if (median) {
    ws.wta.create(H, W, CV_32F);
    wta_out = ws.wta;
  } else {
    wta_out.create(H, W, CV_32F);
  }
  // S holds one pass's sums until the other pass reaches the row; the matching costs are recomputed per
  // row from the census images (in cache) instead of being stored: the volume traffic is the bottleneck.
  // 64-byte aligned, so that rows of whole cache lines can be written with non-temporal stores
  int16_t* S = sized(ws.S, npix * D + 32);
  S += ((64 - (reinterpret_cast<uintptr_t>(S) & 63u)) & 63u) / sizeof(int16_t);
  const size_t rs = size_t(W) * D;
  const uint8_t* img = left.ptr<uint8_t>();
  const int max_cost = params.census_width * params.census_height - 1;
  const int dmin = params.min_disparity;
  // pass states and row buffers kept in the workspace: freeing them per call made glibc trim the heap, so
  // that every call faulted fresh pages in again
  if (!ws.fwd) ws.fwd = std::make_unique<detail::PassState>(nullptr, img, W, H, D, pen, +1, 0u, max_cost);
  if (!ws.bwd) ws.bwd = std::make_unique<detail::PassState>(nullptr, img, W, H, D, pen, -1, 0u, max_cost);
  detail::PassState& fwd = *ws.fwd;
  detail::PassState& bwd = *ws.bwd;
  detail::reset_census_pass(fwd, cl, cr, dmin, img, W, H, D, pen, +1, mask & 0xFu, max_cost);
  detail::reset_census_pass(bwd, cl, cr, dmin, img, W, H, D, pen, -1, (mask >> 4) & 0xFu, max_cost);
  const size_t nwork = detail::wta_work_size(W, D);  // wta_row and pass_row_wta
  int16_t* work0 = sized(ws.work0, nwork);
  int16_t* work1 = sized(ws.work1, nwork);
  int16_t* row0 = sized(ws.row0, rs);  // only where the fused kernels do not apply
  int16_t* row1 = sized(ws.row1, rs);
  // first visit of a row: sums into a cached row, streamed to S; second visit: S + sums -> WTA
  auto store = [&](detail::PassState& st, int y, int16_t* row) {
    if (detail::pass_row_stream(st, y, S + y * rs)) return;
    detail::pass_row(st, y, nullptr, row);
    detail::stream_copy(row, S + y * rs, rs);
  };
  auto finish = [&](detail::PassState& st, int y, int16_t* row, int16_t* work) {
    const detail::WtaParams rp = row_params(y);
    if (detail::pass_row_wta(st, y, S + y * rs, rp, wta_out.ptr<float>(y), work)) return;
    detail::pass_row(st, y, S + y * rs, row);
    detail::wta_row(row, W, D, rp, wta_out.ptr<float>(y), work);
  };

  const uint8_t* rimg = right.ptr<uint8_t>();
  auto census_rows = [&](int y0, int y1) {
    detail::census_rows(img, W, H, params.census_width, params.census_height, y0, y1, cl);
    detail::census_rows(rimg, W, H, params.census_width, params.census_height, y0, y1, cr);
  };
  // WTA -> wta_out; median -> post (in place of nothing: a second image); speckles in place on post;
  // filling: holes of post filled in place, then a median of the filled pixels -> filled.
  cv::Mat post = median ? cv::Mat(H, W, CV_32F) : wta_out;
  float* d = post.ptr<float>();
  auto median_rows = [&](int y0, int y1) {
    if (median) detail::median_rows(wta_out.ptr<float>(), d, W, H, params.median, nullptr, y0, y1);
  };
  const bool speckles = params.speckle_size > 0;
  std::unique_ptr<detail::SpeckleLabels> sl;
  if (speckles)
    sl = std::make_unique<detail::SpeckleLabels>(d, W, H, params.speckle_range, sized(ws.speckle, 3 * npix));
  cv::Mat filled;
  std::unique_ptr<detail::FillState> fs;
  if (params.fill) {
    filled.create(H, W, CV_32F);
    fs = std::make_unique<detail::FillState>(d, W, H, float(params.min_disparity));
    fs->dst = filled.ptr<float>();
  }

  // Two workers (or one) with a blocking barrier: worker 0 owns the top half, worker 1 the bottom half.
  // Phase 1: census of its half and one pass over it (forward pass for the top, backward for the bottom), sums
  // stored in S. Phase 2: each pass continues into the other half, adds the stored sums and runs the
  // winner-take-all, so S is written once and read once. Then median, speckle labelling (bands joined at the
  // seam) and filling, stage by stage. A blocking barrier (not OpenMP's spinning one) keeps a loaded machine
  // from burning the waiting thread's time; with one thread the stages run in order.
  // With 4 or more threads each pass is also split by direction into `stages` stage threads (2, or 4 for 8
  // paths and 8+ threads; sgm_stages.hpp), which follow each other row by row through a ring of row slots:
  // 2 * stages aggregation workers. Census, median, speckles and filling run in one row band per worker.
  const int threads = holoscene::get_num_threads();
  const int stages = H < 2 ? 1 : (threads >= 8 && params.paths == 8) ? 4 : (threads >= 4 ? 2 : 1);
  const int nworkers = stages > 1 ? 2 * stages : (threads >= 2 && H >= 2) ? 2 : 1;
  const int mid = nworkers >= 2 ? H / 2 : H;  // the two passes' halves
  auto band = [&](int k) { return int(int64_t(H) * k / nworkers); };  // worker k's rows: [band(k), band(k + 1))
  holoscene::detail::Barrier barrier(nworkers);

  constexpr int kSlots = 3;
  std::unique_ptr<detail::StageProgress> progress[2];
  int16_t* ring_sums[2] = {nullptr, nullptr};
  uint8_t* ring_costs[2] = {nullptr, nullptr};
  if (stages > 1) {
    for (int p = 0; p < 2; ++p) {
      const unsigned pass_mask = p == 0 ? (mask & 0xFu) : ((mask >> 4) & 0xFu);
      const std::vector<unsigned> masks = detail::stage_masks(pass_mask, stages);
      if (int(masks.size()) != stages) bad("internal: no split of the SGM pass into the stages asked");
      auto& states = ws.stage_state[p];
      if (states.size() < size_t(stages)) states.resize(stages);
      for (int j = 0; j < stages; ++j) {
        if (!states[j]) states[j] = std::make_unique<detail::PassState>(nullptr, img, W, H, D, pen, 1, 0u, max_cost);
        detail::reset_census_pass(*states[j], cl, cr, dmin, img, W, H, D, pen, p == 0 ? +1 : -1, masks[j], max_cost);
      }
      int16_t* r = sized(ws.ring_sums[p], kSlots * rs + 32);
      ring_sums[p] = r + ((64 - (reinterpret_cast<uintptr_t>(r) & 63u)) & 63u) / sizeof(int16_t);
      ring_costs[p] = sized(ws.ring_costs[p], kSlots * rs);
      sized(ws.ring_rev[p], size_t(W) + D);
      progress[p] = std::make_unique<detail::StageProgress>(stages, kSlots);
    }
  }

  // post-processing of worker tid's band (after a barrier: every row of the WTA output is done); the fill's
  // two scans run on workers 0 and 1
  auto post_rows = [&](int tid) {
    const int b0 = band(tid), b1 = band(tid + 1);
    if (weak) {  // reads the neighbour bands' checked pixels, which it never writes; the median reads its output
      detail::support_rows(wta_out.ptr<float>(), weak, W, H, params.lr_support, b0, b1);
      barrier.wait();
    }
    median_rows(b0, b1);
    if (speckles) {
      sl->label_rows(b0, b1);  // reads only the band, which this worker just wrote
      barrier.wait();
      if (tid == 0)
        for (int k = 1; k < nworkers; ++k)
          if (band(k) > band(k - 1) && band(k) < H) sl->merge_seam(band(k));
      barrier.wait();
      sl->apply_rows(b0, b1, params.speckle_size);
    }
    if (fs) {
      fs->mark_rows(b0, b1);
      barrier.wait();
      if (tid == 0) fs->prepare();
      barrier.wait();
      if (!fs->active()) return;
      if (nworkers == 1) {
        fs->scan(true);
        fs->scan(false);
      } else if (tid < 2) {
        fs->scan(tid == 0);
      }
      barrier.wait();
      fs->combine_rows(b0, b1);
      barrier.wait();
      if (fs->unreached.load()) {
        if (tid == 0) fs->sweep();
        barrier.wait();
      }
      fs->median_rows_filled(b0, b1);
    }
  };

  auto worker = [&](int tid) {
    const int y0 = tid == 0 ? 0 : mid, y1 = tid == 0 ? mid : H;
    int16_t* row = tid == 0 ? row0 : row1;
    int16_t* work = tid == 0 ? work0 : work1;
    census_rows(y0, y1);
    if (tid == 0)
      for (int y = 0; y < mid; ++y) store(fwd, y, row);
    else
      for (int y = H - 1; y >= mid; --y) store(bwd, y, row);
    detail::stream_fence();
    barrier.wait();
    if (nworkers == 1) {
      for (int y = H - 1; y >= 0; --y) finish(bwd, y, row, work);
    } else if (tid == 0) {
      for (int y = mid; y < H; ++y) finish(fwd, y, row, work);
    } else {
      for (int y = mid - 1; y >= 0; --y) finish(bwd, y, row, work);
    }
    barrier.wait();
    post_rows(tid);
  };

  // split passes: worker w runs stage w % stages of pass w / stages (0 forward, 1 backward)
  auto stage_worker = [&](int w) {
    const int p = w / stages, j = w % stages;
    census_rows(band(w), band(w + 1));
    barrier.wait();
    detail::PassState& st = *ws.stage_state[p][j];
    const bool last = j == stages - 1;
    int16_t* row = p == 0 ? row0 : row1;  // the last stage's, where the fused kernels do not apply
    int16_t* work = p == 0 ? work0 : work1;
    uint64_t* rev = ws.ring_rev[p].data();
    auto step = [&](int n, bool second) {  // the pass's n-th row; second: phase 2 (S holds the other pass)
      const int y = p == 0 ? n : H - 1 - n;
      progress[p]->wait_turn(j, n);
      int16_t* slot = ring_sums[p] + size_t(n % kSlots) * rs;
      uint8_t* costs = ring_costs[p] + size_t(n % kSlots) * rs;
      if (j == 0) detail::hamming_cost_row(cl + size_t(y) * W, cr + size_t(y) * W, W, dmin, D, rev, costs);
      st.cost_row = costs;
      const int16_t* in = j > 0 ? slot : (second ? S + y * rs : nullptr);
      if (!last) {
        detail::pass_row(st, y, in, slot);
      } else if (!second) {
        if (!detail::pass_row_stream(st, y, S + y * rs, in)) {
          detail::pass_row(st, y, in, slot);
          detail::stream_copy(slot, S + y * rs, rs);
        }
      } else {
        const detail::WtaParams rp = row_params(y);
        if (!detail::pass_row_wta(st, y, in, rp, wta_out.ptr<float>(y), work)) {
          detail::pass_row(st, y, in, row);
          detail::wta_row(row, W, D, rp, wta_out.ptr<float>(y), work);
        }
      }
      progress[p]->finish(j, n);
    };
    const int first_rows = p == 0 ? mid : H - mid;  // phase 1: the top half (forward), the bottom (backward)
    for (int n = 0; n < first_rows; ++n) step(n, false);
    detail::stream_fence();
    barrier.wait();
    for (int n = first_rows; n < H; ++n) step(n, true);
    barrier.wait();
    post_rows(w);
  };

  auto run_worker = [&](int w) { stages > 1 ? stage_worker(w) : worker(w); };
  if (nworkers == 1) {
    worker(0);
  } else {
    std::exception_ptr err;
    std::mutex err_mutex;
    auto abandon = [&] {
      barrier.abandon();
      for (auto& pr : progress)
        if (pr) pr->abandon();
    };
    std::vector<std::thread> helpers;
    helpers.reserve(nworkers - 1);
    for (int w = 1; w < nworkers; ++w)
      helpers.emplace_back([&, w] {
        try {
          run_worker(w);
        } catch (...) {
          std::lock_guard<std::mutex> lock(err_mutex);
          if (!err) err = std::current_exception();
          abandon();
        }
      });
    try {
      run_worker(0);
    } catch (...) {
      abandon();
      for (auto& t : helpers) t.join();
      throw;
    }
    for (auto& t : helpers) t.join();
    if (err) std::rethrow_exception(err);
  }
  if (fs && fs->active()) return filled;
  return post;
}

}  // namespace

cv::Mat compute_disparity(const cv::Mat& left, const cv::Mat& right, const SGMParams& params) {
  params.validate(0);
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
