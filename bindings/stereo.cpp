// Bindings of the stereo module (cpp/include/holoscene/stereo/): holoscene._core.stereo.
#include <pybind11/numpy.h>

#include <limits>

#include "array_checks.hpp"
#include "holoscene/stereo/sgm.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

cv::Mat wrap_image(const py::array& a) {
  const int h = int(a.shape(0)), w = int(a.shape(1));
  const int type = a.ndim() == 3 ? CV_8UC3 : CV_8UC1;
  return cv::Mat(h, w, type, const_cast<void*>(a.data()));
}

template <class Fn>
py::array_t<float> checked_compute(const py::array& left, const py::array& right, Fn&& fn) {
  require_image_u8(left, "left");
  require_image_u8(right, "right");
  if (left.ndim() != right.ndim() || left.shape(0) != right.shape(0) || left.shape(1) != right.shape(1) ||
      (left.ndim() == 3 && left.shape(2) != right.shape(2)))
    throw py::value_error("left and right must have the same shape, got " + shape_str(left) + " and " +
                          shape_str(right));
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
  py::class_<stereo::SGMParams>(sub, "SGMParams", "Parameters of Semi-Global Matching (see holoscene/stereo/sgm.hpp).")
      .def(py::init<>())
      .def_readwrite("min_disparity", &stereo::SGMParams::min_disparity)
      .def_readwrite("max_disparity", &stereo::SGMParams::max_disparity)
      .def_readwrite("paths", &stereo::SGMParams::paths)
      .def_readwrite("p1", &stereo::SGMParams::p1)
      .def_readwrite("p2", &stereo::SGMParams::p2)
      .def_readwrite("p2_gamma", &stereo::SGMParams::p2_gamma)
      .def_readwrite("census_width", &stereo::SGMParams::census_width)
      .def_readwrite("census_height", &stereo::SGMParams::census_height)
      .def_readwrite("uniqueness", &stereo::SGMParams::uniqueness)
      .def_readwrite("lr_max_diff", &stereo::SGMParams::lr_max_diff)
      .def_readwrite("subpixel", &stereo::SGMParams::subpixel)
      .def_readwrite("median", &stereo::SGMParams::median)
      .def_readwrite("speckle_size", &stereo::SGMParams::speckle_size)
      .def_readwrite("speckle_range", &stereo::SGMParams::speckle_range)
      .def_readwrite("fill", &stereo::SGMParams::fill)
      .def("validate", &stereo::SGMParams::validate, py::arg("width") = 0,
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
