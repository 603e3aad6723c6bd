// Bindings of the stereo module (cpp/include/holoscene/stereo/): holoscene._core.stereo.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "array_checks.hpp"
#include "holoscene/stereo/ground.hpp"
#include "holoscene/stereo/sgm.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

/// An (H, W) or (H, W, 3) uint8 C-contiguous array, which wrap_image can view (may be empty).
void require_image_view_u8(const py::array& a, const char* name) {
  require_dtype<uint8_t>(a, name);
  require_ndim(a, name, {2, 3}, "(H, W) or (H, W, 3)");
  if (a.ndim() == 3 && a.shape(2) != 3)
    throw py::value_error(std::string(name) + " must have shape (H, W) or (H, W, 3), got " + shape_str(a));
  require_c_contiguous(a, name);
}

cv::Mat wrap_image(const py::array& a) {
  const int h = int(a.shape(0)), w = int(a.shape(1));
  const int type = a.ndim() == 3 ? CV_8UC3 : CV_8UC1;
  return cv::Mat(h, w, type, const_cast<void*>(a.data()));
}

template <class Fn>
py::array_t<float> checked_compute(const py::array& left, const py::array& right, Fn&& fn) {
  // What only a numpy array can get wrong (dtype, ndim, a third axis other than 3, strides, int overflow) is
  // checked here; emptiness and equal shapes are checked once, by the core (same messages).
  require_image_view_u8(left, "left");
  require_image_view_u8(right, "right");
  if (left.shape(0) > std::numeric_limits<int>::max() / 2 || left.shape(1) > std::numeric_limits<int>::max() / 2)
    throw py::value_error("left is too large, got shape " + shape_str(left));
  const cv::Mat l = wrap_image(left), r = wrap_image(right);
  cv::Mat disp;
  {
    py::gil_scoped_release release;
    disp = fn(l, r);
  }
  // the array takes over the (continuous, freshly allocated) result instead of copying it
  if (!disp.isContinuous() || disp.type() != CV_32F) disp = disp.clone();
  auto* owner = new cv::Mat(std::move(disp));
  py::capsule keep(owner, [](void* p) { delete static_cast<cv::Mat*>(p); });
  return py::array_t<float>({owner->rows, owner->cols}, owner->ptr<float>(), keep);
}


using FArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

/// A non-empty (H, W) float32 disparity map (ground.py has checked and converted it; the checks here only
/// keep a direct call from crashing).
FArray disparity_arg(const FArray& d) {
  if (d.ndim() != 2) throw py::value_error("disparity must have shape (H, W), got " + shape_str(d));
  require_nonempty(d, "disparity");
  return d;
}

void bind_ground(py::module_& sub) {
  sub.def("max_finite", [](const FArray& d) {
    disparity_arg(d);
    return stereo::max_finite(d.data(), int(d.shape(0)), int(d.shape(1)));
  }, py::arg("disparity"), "Largest finite value of the map (-inf if none).");
  sub.def("v_disparity_sums", [](const FArray& d, int bins, int k, float slope, float half_slope) {
    disparity_arg(d);
    const int H = int(d.shape(0)), W = int(d.shape(1));
    if (bins < 1 || bins > (1 << 24)) throw py::value_error("bins must be in [1, 2^24], got " + std::to_string(bins));
    if (k < 0 || (k > 0 && 2 * k > H - 1)) throw py::value_error("k must be 0 or in [1, (H - 1) / 2], got " + std::to_string(k));
    py::array_t<int64_t> counts({py::ssize_t(H), py::ssize_t(bins)});
    py::array_t<double> sums({py::ssize_t(H), py::ssize_t(bins)});
    {
      const float* dp = d.data();
      int64_t* cp = counts.mutable_data();
      double* sp = sums.mutable_data();
      py::gil_scoped_release nogil;
      stereo::v_disparity_sums(dp, H, W, bins, stereo::SlopeFilter{k, slope, half_slope}, cp, sp);
    }
    return py::make_tuple(counts, sums);
  }, py::arg("disparity"), py::arg("bins"), py::arg("k") = 0, py::arg("slope") = 0.0f, py::arg("half_slope") = 0.0f,
     "(counts int64 (H, bins), sums float64 (H, bins)) of the v-disparity image; k > 0 keeps only the pixels "
     "whose disparity changes over 2k rows like slope (|g - slope| < half_slope, float32).");
  sub.def("best_ground_line", [](const py::array_t<int64_t, py::array::c_style | py::array::forcecast>& counts,
                                 const std::vector<double>& slopes, const std::vector<double>& intercepts,
                                 int64_t min_cell, double band, double violation_weight, double min_slope,
                                 double max_slope, int min_support_rows, double min_span) {
    if (counts.ndim() != 2) throw py::value_error("counts must have shape (H, D), got " + shape_str(counts));
    if (slopes.size() != intercepts.size()) throw py::value_error("slopes and intercepts must have the same length");
    const stereo::LineScoring p{min_cell, band, violation_weight, min_slope, max_slope, min_support_rows, min_span};
    return stereo::best_ground_line(counts.data(), int(counts.shape(0)), int(counts.shape(1)), slopes.data(),
                                    intercepts.data(), int(slopes.size()), p);
  }, py::arg("counts"), py::arg("slopes"), py::arg("intercepts"), py::arg("min_cell"), py::arg("band"),
     py::arg("violation_weight"), py::arg("min_slope"), py::arg("max_slope"), py::arg("min_support_rows"),
     py::arg("min_span"), "Index of the best-scoring ground line candidate, -1 if none qualifies.");
  sub.def("count_ground_inliers", [](const FArray& d, double slope, double intercept, double horizon, double band) {
    disparity_arg(d);
    const auto r = stereo::count_ground_inliers(d.data(), int(d.shape(0)), int(d.shape(1)), slope, intercept, horizon, band);
    return py::make_tuple(r.below, r.inliers);
  }, py::arg("disparity"), py::arg("slope"), py::arg("intercept"), py::arg("horizon"), py::arg("band"),
     "(valid pixels at or below the horizon, those within band of the line).");
  sub.def("label_ground_pixels", [](const FArray& d, double slope, double intercept, double horizon, double tolerance) {
    disparity_arg(d);
    const int H = int(d.shape(0)), W = int(d.shape(1));
    py::array_t<uint8_t> out({py::ssize_t(H), py::ssize_t(W)});
    {
      const float* dp = d.data();
      uint8_t* op = out.mutable_data();
      py::gil_scoped_release nogil;
      stereo::label_ground_pixels(dp, H, W, slope, intercept, horizon, tolerance, op);
    }
    return out;
  }, py::arg("disparity"), py::arg("slope"), py::arg("intercept"), py::arg("horizon"), py::arg("tolerance"),
     "uint8 (H, W) labels: 0 unknown/invalid, 1 road, 2 obstacle.");
}

}  // namespace

void init_stereo(py::module_& m) {
  auto sub = m.def_submodule("stereo", "Level-0 stereo kernels (Semi-Global Matching).");
  py::class_<stereo::SGMParams> params(sub, "SGMParams",
                                       "Parameters of Semi-Global Matching (see holoscene/stereo/sgm.hpp).");
  params.def(py::init<>());
#define HOLOSCENE_BIND_FIELD(type, name, value) params.def_readwrite(#name, &stereo::SGMParams::name);
  HOLOSCENE_SGM_PARAM_FIELDS(HOLOSCENE_BIND_FIELD)
#undef HOLOSCENE_BIND_FIELD
  params.def_static(
      "fields",
      [] {
        const stereo::SGMParams defaults;
        std::vector<std::pair<std::string, py::object>> f;
#define HOLOSCENE_FIELD_DEFAULT(type, name, value) f.emplace_back(#name, py::cast(defaults.name));
        HOLOSCENE_SGM_PARAM_FIELDS(HOLOSCENE_FIELD_DEFAULT)
#undef HOLOSCENE_FIELD_DEFAULT
        return f;
      },
      "The C++ fields in declaration order as (name, default) pairs (the Python SGMConfig is checked against it).");
  params.def("validate", &stereo::SGMParams::validate, py::arg("width") = 0,
             "Raise ValueError if a parameter is out of range (width <= 0 skips the image-size checks).");
  py::class_<stereo::SGM>(sub, "SGM", "Semi-Global Matching matcher (keeps its buffers between calls).")
      .def(py::init<const stereo::SGMParams&>(), py::arg("params"))
      .def_property_readonly("params", &stereo::SGM::params)
      .def(
          "compute",
          [](const stereo::SGM& self, const py::array& left, const py::array& right) {
            return checked_compute(left, right, [&](const cv::Mat& l, const cv::Mat& r) { return self.compute(l, r); });
          },
          py::arg("left"), py::arg("right"),
          "Disparity (float32 (H, W), NaN = invalid) of left against right, (H, W) or (H, W, 3) uint8 images.");
  sub.def(
      "sgm_compute",
      [](const py::array& left, const py::array& right, const stereo::SGMParams& params) {
        return checked_compute(left, right,
                               [&](const cv::Mat& l, const cv::Mat& r) { return stereo::compute_disparity(l, r, params); });
      }, py::arg("left"), py::arg("right"), py::arg("params"),
          "Disparity (float32 (H, W), NaN = invalid) of left against right, (H, W) or (H, W, 3) uint8 images.");
  bind_ground(sub);
}

}  // namespace holoscene::bindings
