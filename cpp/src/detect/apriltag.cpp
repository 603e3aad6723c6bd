#include "holoscene/detect/apriltag.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>

#include "../core/format.hpp"

namespace holoscene::detect {

using holoscene::detail::format_number;

namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
};

const FamilyEntry& find_family(const std::string& name) {
  for (const auto& f : kFamilies)
    if (name == f.name) return f;
  std::string known;
  for (const auto& f : kFamilies) known += (known.empty() ? "" : ", ") + std::string(f.name);
  throw std::invalid_argument("family must be one of " + known + ", got '" + name + "'");
}

/// RAII owner of a created family.
struct FamilyHandle {
  const FamilyEntry* entry;
  apriltag_family_t* fam;
  explicit FamilyHandle(const std::string& name) : entry(&find_family(name)), fam(entry->create()) {
    if (!fam) throw std::runtime_error("libapriltag failed to create family " + name);
  }
  ~FamilyHandle() { entry->destroy(fam); }
  FamilyHandle(const FamilyHandle&) = delete;
  FamilyHandle& operator=(const FamilyHandle&) = delete;
};

}  // namespace

std::vector<std::string> apriltag_families() {
  std::vector<std::string> out;
  for (const auto& f : kFamilies) out.emplace_back(f.name);
  return out;
}

int apriltag_family_size(const std::string& family) {
  FamilyHandle h(family);
  return static_cast<int>(h.fam->ncodes);
}

cv::Mat apriltag_bitmap(const std::string& family, int tag_id) {
  FamilyHandle h(family);
  if (tag_id < 0 || static_cast<uint32_t>(tag_id) >= h.fam->ncodes)
    throw std::invalid_argument("tag_id must be in [0, " + std::to_string(h.fam->ncodes) + ") for " + family +
                                ", got " + std::to_string(tag_id));
  image_u8_t* im = apriltag_to_image(h.fam, tag_id);
  if (!im) throw std::runtime_error("apriltag_to_image failed for " + family + " id " + std::to_string(tag_id));
  cv::Mat out(im->height, im->width, CV_8UC1);
  for (int y = 0; y < im->height; ++y) std::memcpy(out.ptr<uint8_t>(y), im->buf + y * im->stride, im->width);
  // image_u8_destroy is exported only by libapriltag-utils (not linked); libapriltag allocates the image with
  // calloc (image_u8_create_stride: buffer + struct), and image_u8_destroy is exactly these two free() calls.
  std::free(im->buf);
  std::free(im);
  return out;
}

std::pair<int, int> apriltag_quad_cells(const std::string& family) {
  FamilyHandle h(family);
  const int total = h.fam->total_width, border = h.fam->width_at_border;
  return {(total - border) / 2, (total + border) / 2};
}

struct AprilTagDetector::Impl {
  AprilTagDetectorConfig config;
  FamilyHandle family;
  apriltag_detector_t* td = nullptr;
  std::mutex mutex;

  explicit Impl(const AprilTagDetectorConfig& c) : config(c), family(c.family) {
    if (c.max_hamming < 0 || c.max_hamming > 2)
      throw std::invalid_argument("max_hamming must be in [0, 2], got " + std::to_string(c.max_hamming));
    if (c.nthreads < 1) throw std::invalid_argument("nthreads must be >= 1, got " + std::to_string(c.nthreads));
    if (!(c.quad_decimate >= 1.0f))
      throw std::invalid_argument("quad_decimate must be >= 1, got " + format_number(c.quad_decimate, 7));
    if (!(c.quad_sigma >= 0.0f))
      throw std::invalid_argument("quad_sigma must be >= 0, got " + format_number(c.quad_sigma, 7));
    if (!(c.decode_sharpening >= 0.0))
      throw std::invalid_argument("decode_sharpening must be >= 0, got " + format_number(c.decode_sharpening));
    td = apriltag_detector_create();
    if (!td) throw std::runtime_error("apriltag_detector_create failed");
    apriltag_detector_add_family_bits(td, family.fam, c.max_hamming);
    td->nthreads = c.nthreads;
    td->quad_decimate = c.quad_decimate;
    td->quad_sigma = c.quad_sigma;
    td->refine_edges = c.refine_edges;
    td->decode_sharpening = c.decode_sharpening;
  }
  ~Impl() {
    if (td) apriltag_detector_destroy(td);
  }
};

AprilTagDetector::AprilTagDetector(const AprilTagDetectorConfig& config) : impl_(std::make_unique<Impl>(config)) {}
AprilTagDetector::~AprilTagDetector() = default;

const AprilTagDetectorConfig& AprilTagDetector::config() const { return impl_->config; }

std::vector<AprilTagDetection> AprilTagDetector::detect(const cv::Mat& grey) const {
  return detect_impl(grey, nullptr);
}

std::vector<AprilTagDetection> AprilTagDetector::detect(const cv::Mat& grey, const AprilTagPoseParams& pose) const {
  const double v[5] = {pose.tag_size, pose.fx, pose.fy, pose.cx, pose.cy};
  for (double x : v)
    if (!std::isfinite(x)) throw std::invalid_argument("pose parameters (tag_size, fx, fy, cx, cy) must be finite");
  if (!(pose.tag_size > 0)) throw std::invalid_argument("tag_size must be > 0, got " + format_number(pose.tag_size));
  if (!(pose.fx > 0) || !(pose.fy > 0))
    throw std::invalid_argument("fx and fy must be > 0, got " + format_number(pose.fx) + " and " +
                                format_number(pose.fy));
  return detect_impl(grey, &pose);
}

std::vector<AprilTagDetection> AprilTagDetector::detect_impl(const cv::Mat& grey,
                                                             const AprilTagPoseParams* pose) const {
  if (grey.empty()) throw std::invalid_argument("image must not be empty");
  if (grey.type() != CV_8UC1)
    throw std::invalid_argument("image must be 8-bit single-channel (CV_8UC1), got type " + std::to_string(grey.type()) +
                                " with " + std::to_string(grey.channels()) + " channels");
  if (grey.rows < 8 || grey.cols < 8)
    throw std::invalid_argument("image must be at least 8x8 pixels, got " + std::to_string(grey.cols) + "x" +
                                std::to_string(grey.rows));
  cv::Mat img = grey.isContinuous() ? grey : grey.clone();
  image_u8_t im{img.cols, img.rows, static_cast<int32_t>(img.step[0]), img.data};

  std::vector<AprilTagDetection> out;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  zarray_t* dets = apriltag_detector_detect(impl_->td, &im);
  if (!dets) throw std::runtime_error("apriltag_detector_detect failed");
  out.reserve(zarray_size(dets));
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(dets, i, &d);
    AprilTagDetection r;
    r.family = d->family && d->family->name ? d->family->name : impl_->config.family;
    r.id = d->id;
    r.hamming = d->hamming;
    r.decision_margin = d->decision_margin;
    // libapriltag puts pixel centres at +0.5 (a pixel spans [x, x + 1]); OpenCV, K and the rest of holoscene put
    // them at integers, so its corners read 0.5 px right and low of the true ones (measured on rendered tags).
    constexpr double kHalf = 0.5;
    r.center = Eigen::Vector2d(d->c[0] - kHalf, d->c[1] - kHalf);
    for (int k = 0; k < 4; ++k) {
      r.corners(k, 0) = d->p[k][0] - kHalf;
      r.corners(k, 1) = d->p[k][1] - kHalf;
    }
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) r.homography(a, b) = MATD_EL(d->H, a, b);
    r.homography.row(0) -= kHalf * r.homography.row(2);  // shift(-0.5) * H, same convention as the corners
    r.homography.row(1) -= kHalf * r.homography.row(2);
    if (pose) {
      // estimate_tag_pose reads libapriltag's own homography, so it gets the principal point in its convention.
      apriltag_detection_info_t info{d, pose->tag_size, pose->fx, pose->fy, pose->cx + kHalf, pose->cy + kHalf};
      apriltag_pose_t est{nullptr, nullptr};
      r.pose_error = estimate_tag_pose(&info, &est);
      if (est.R && est.t) {
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) r.T_cam_tag(a, b) = MATD_EL(est.R, a, b);
          r.T_cam_tag(a, 3) = MATD_EL(est.t, a, 0);
        }
        r.has_pose = r.T_cam_tag.allFinite();
      }
      // matd_destroy lives in libapriltag-utils (not linked); a matd_t is one calloc block (flexible array).
      std::free(est.R);
      std::free(est.t);
    }
    out.push_back(std::move(r));
  }
  apriltag_detections_destroy(dets);
  return out;
}

}  // namespace holoscene::detect
