#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstring>

#include "array_checks.hpp"
#include "holoscene/detect/apriltag.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

py::array_t<uint8_t> mat_to_array(const cv::Mat& m) {
  py::array_t<uint8_t> out({m.rows, m.cols});
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.mutable_data(y, 0), m.ptr<uint8_t>(y), m.cols);
  return out;
}

py::dict detection_to_dict(const holoscene::detect::AprilTagDetection& d) {
  py::dict r;
  r["family"] = d.family;
  r["id"] = d.id;
  r["hamming"] = d.hamming;
  r["decision_margin"] = d.decision_margin;
  py::array_t<double> c(2);
  c.mutable_at(0) = d.center.x();
  c.mutable_at(1) = d.center.y();
  r["center"] = c;
  py::array_t<double> corners({4, 2});
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 2; ++j) corners.mutable_at(k, j) = d.corners(k, j);
  r["corners"] = corners;
  py::array_t<double> H({3, 3});
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) H.mutable_at(a, b) = d.homography(a, b);
  r["homography"] = H;
  if (d.has_pose) {
    py::array_t<double> T({4, 4});
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) T.mutable_at(a, b) = d.T_cam_tag(a, b);
    r["T_cam_tag"] = T;
    r["pose_error"] = d.pose_error;
  }
  return r;
}

// Validated copy of an (H, W) uint8 array into a Mat we own (taken with the GIL held).
cv::Mat grey_copy(const py::array& image) {
  require_dtype<uint8_t>(image, "image");
  require_ndim(image, "image", {2}, "(H, W) (grey)");
  require_nonempty(image, "image");
  require_c_contiguous(image, "image");
  cv::Mat grey(static_cast<int>(image.shape(0)), static_cast<int>(image.shape(1)), CV_8UC1);
  std::memcpy(grey.data, image.data(), static_cast<size_t>(image.shape(0) * image.shape(1)));
  return grey;
}

}  // namespace

void init_detect(py::module_& m) {
  using namespace holoscene::detect;
  auto sub = m.def_submodule("detect", "Detection kernels (AprilTag via libapriltag).");

  sub.def("apriltag_families", &apriltag_families, "Names of the AprilTag families libapriltag provides.");
  sub.def("apriltag_family_size", &apriltag_family_size, py::arg("family"), "Number of codes of a family.");
  sub.def("apriltag_quad_cells", &holoscene::detect::apriltag_quad_cells, py::arg("family"),
          "(first, last + 1) bitmap cell of the quad the detector finds (its side is the pose's tag_size).");
  sub.def("apriltag_bitmap", [](const std::string& family, int tag_id) {
    return mat_to_array(apriltag_bitmap(family, tag_id));
  }, py::arg("family"), py::arg("tag_id"),
  "Tag bitmap (S, S) uint8, one pixel per cell, including the white border (0 black, 255 white).");

  py::class_<AprilTagDetectorConfig>(sub, "AprilTagDetectorConfig")
      .def(py::init<>())
      .def_readwrite("family", &AprilTagDetectorConfig::family)
      .def_readwrite("max_hamming", &AprilTagDetectorConfig::max_hamming)
      .def_readwrite("nthreads", &AprilTagDetectorConfig::nthreads)
      .def_readwrite("quad_decimate", &AprilTagDetectorConfig::quad_decimate)
      .def_readwrite("quad_sigma", &AprilTagDetectorConfig::quad_sigma)
      .def_readwrite("refine_edges", &AprilTagDetectorConfig::refine_edges)
      .def_readwrite("decode_sharpening", &AprilTagDetectorConfig::decode_sharpening);

  py::class_<AprilTagDetector>(sub, "AprilTagDetector")
      .def(py::init<const AprilTagDetectorConfig&>(), py::arg("config"))
      .def("detect", [](const AprilTagDetector& self, py::array image) {
        cv::Mat grey = grey_copy(image);
        std::vector<AprilTagDetection> dets;
        {
          py::gil_scoped_release release;
          dets = self.detect(grey);
        }
        py::list out;
        for (const auto& d : dets) out.append(detection_to_dict(d));
        return out;
      }, py::arg("image"), "Detect tags in an (H, W) uint8 grey image; list of dicts.")
      .def("detect_with_pose", [](const AprilTagDetector& self, py::array image, double tag_size, double fx,
                                  double fy, double cx, double cy) {
        cv::Mat grey = grey_copy(image);
        AprilTagPoseParams p{tag_size, fx, fy, cx, cy};
        std::vector<AprilTagDetection> dets;
        {
          py::gil_scoped_release release;
          dets = self.detect(grey, p);
        }
        py::list out;
        for (const auto& d : dets) out.append(detection_to_dict(d));
        return out;
      }, py::arg("image"), py::arg("tag_size"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
      "Detect tags and estimate their poses (T_cam_tag, pose_error) for a black-square side tag_size (m).");
  init_detect_onnx(sub);
  init_detect_hog(sub);
  init_detect_bow(sub);
}

}  // namespace holoscene::bindings
