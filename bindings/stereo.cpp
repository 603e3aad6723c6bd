// Bindings of the stereo module (cpp/include/holoscene/stereo/): holoscene._core.stereo.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "array_checks.hpp"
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
}

}  // namespace holoscene::bindings
