// HOG pedestrian detector (holoscene::detect::HOGPedestrianDetector), registered into holoscene._core.detect.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "array_checks.hpp"
#include "holoscene/detect/hog.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using holoscene::detect::HOGConfig;
using holoscene::detect::HOGDetection;
using holoscene::detect::HOGPedestrianDetector;

// Validated copy of an (H, W) or (H, W, 3) uint8 array into a Mat we own (taken with the GIL held).
cv::Mat image_copy(const py::array& image) {
  require_image_u8(image, "image");
  const int h = static_cast<int>(image.shape(0)), w = static_cast<int>(image.shape(1));
  const int ch = image.ndim() == 3 ? 3 : 1;
  cv::Mat m(h, w, ch == 3 ? CV_8UC3 : CV_8UC1);
  std::memcpy(m.data, image.data(), static_cast<size_t>(h) * w * ch);
  return m;
}

std::vector<Eigen::Vector4d> boxes_from(const py::array& boxes) {
  require_dtype<double>(boxes, "boxes");
  if (boxes.ndim() != 2 || boxes.shape(1) != 4)
    throw py::value_error("boxes must have shape (N, 4) [x0, y0, x1, y1], got " + shape_str(boxes));
  require_c_contiguous(boxes, "boxes");
  auto r = boxes.unchecked<double, 2>();
  std::vector<Eigen::Vector4d> out(static_cast<size_t>(r.shape(0)));
  for (py::ssize_t i = 0; i < r.shape(0); ++i) {
    for (int j = 0; j < 4; ++j) {
      if (!std::isfinite(r(i, j)))
        throw py::value_error("boxes must be finite, got " + std::to_string(r(i, j)) + " in row " + std::to_string(i));
      out[i][j] = r(i, j);
    }
  }
  return out;
}

py::array_t<double> box_array(const std::vector<Eigen::Vector4d>& v) {
  py::array_t<double> a({static_cast<py::ssize_t>(v.size()), static_cast<py::ssize_t>(4)});
  auto w = a.mutable_unchecked<2>();
  for (size_t i = 0; i < v.size(); ++i)
    for (int j = 0; j < 4; ++j) w(i, j) = v[i][j];
  return a;
}

// The detections as arrays: boxes (N, 4), windows (N, 4), svm_scores (N,), scores (N,).
py::dict to_dict(const std::vector<HOGDetection>& dets) {
  std::vector<Eigen::Vector4d> boxes, windows;
  py::array_t<double> svm(static_cast<py::ssize_t>(dets.size())), score(static_cast<py::ssize_t>(dets.size()));
  for (size_t i = 0; i < dets.size(); ++i) {
    boxes.push_back(dets[i].box);
    windows.push_back(dets[i].window);
    svm.mutable_at(i) = dets[i].svm_score;
    score.mutable_at(i) = dets[i].score;
  }
  py::dict d;
  d["boxes"] = box_array(boxes);
  d["windows"] = box_array(windows);
  d["svm_scores"] = svm;
  d["scores"] = score;
  return d;
}

/// Binding of a candidate-box method (score_windows / detect_windows): the arrays are converted with the GIL
/// held, the method runs without it.
template <class Method>
auto on_windows(Method method) {
  return [method](const HOGPedestrianDetector& self, const py::array& image, const py::array& boxes) {
    cv::Mat m = image_copy(image);
    std::vector<Eigen::Vector4d> b = boxes_from(boxes);
    std::vector<HOGDetection> dets;
    {
      py::gil_scoped_release release;
      dets = (self.*method)(m, b);
    }
    return to_dict(dets);
  };
}

}  // namespace

void init_detect_hog(py::module_& detect) {
  using namespace holoscene::detect;

  detect.def("hog_window_geometry", [] {
    HOGWindowGeometry g = hog_window_geometry();
    py::dict d;
    d["width_fraction"] = g.width_fraction;
    d["height_fraction"] = g.height_fraction;
    d["center_y_fraction"] = g.center_y_fraction;
    return d;
  }, "Where the person sits in the 64x128 window of the default people model (fractions of the window).");
  detect.def("hog_tight_box", [](const py::array& windows) {
    std::vector<Eigen::Vector4d> w = boxes_from(windows);
    for (auto& b : w) b = hog_tight_box(b);
    return box_array(w);
  }, py::arg("windows"), "Tight person boxes (N, 4) of detection windows (N, 4).");
  detect.def("hog_window_for_box", [](const py::array& boxes) {
    std::vector<Eigen::Vector4d> b = boxes_from(boxes);
    for (auto& x : b) x = hog_window_for_box(x);
    return box_array(b);
  }, py::arg("boxes"), "Detection windows (N, 4) whose tight boxes have the heights and centres of boxes (N, 4).");

  detect.def("hog_opencv_detect_multiscale", [](const py::array& image, double upscale, double hit_threshold) {
    cv::Mat m = image_copy(image);
    std::vector<HOGDetection> dets;
    {
      py::gil_scoped_release release;
      dets = hog_opencv_detect_multiscale(m, upscale, hit_threshold);
    }
    return to_dict(dets);
  }, py::arg("image"), py::arg("upscale") = 1.0, py::arg("hit_threshold") = 0.0,
  "Reference: OpenCV's detectMultiScale (default people SVM, grouped windows) on the upscaled image.");

  py::class_<HOGConfig>(detect, "HOGConfig")
      .def(py::init<>())
      .def_readwrite("upscale", &HOGConfig::upscale)
      .def_readwrite("scale_step", &HOGConfig::scale_step)
      .def_readwrite("stride", &HOGConfig::stride)
      .def_readwrite("border", &HOGConfig::border)
      .def_readwrite("hit_threshold", &HOGConfig::hit_threshold)
      .def_readwrite("nms_iou", &HOGConfig::nms_iou)
      .def_readwrite("min_height", &HOGConfig::min_height)
      .def_readwrite("max_height", &HOGConfig::max_height)
      .def_readwrite("calibration_slope", &HOGConfig::calibration_slope)
      .def_readwrite("calibration_offset", &HOGConfig::calibration_offset)
      .def("validate", &HOGConfig::validate, "Raise ValueError naming the first field out of its range.");

  py::class_<HOGPedestrianDetector>(detect, "HOGPedestrianDetector")
      .def(py::init<const HOGConfig&>(), py::arg("config"))
      .def("detect", [](const HOGPedestrianDetector& self, const py::array& image) {
        cv::Mat m = image_copy(image);
        std::vector<HOGDetection> dets;
        {
          py::gil_scoped_release release;
          dets = self.detect(m);
        }
        return to_dict(dets);
      }, py::arg("image"),
      "Full-image multi-scale search; dict of boxes (N, 4), windows (N, 4), svm_scores (N,), scores (N,).")
      .def("score_windows", on_windows(&HOGPedestrianDetector::score_windows), py::arg("image"), py::arg("boxes"),
           "Score every candidate box (input order, no threshold, no NMS).")
      .def("detect_windows", on_windows(&HOGPedestrianDetector::detect_windows), py::arg("image"), py::arg("boxes"),
           "Score candidate boxes, then the hit threshold and NMS.");
}

}  // namespace holoscene::bindings
