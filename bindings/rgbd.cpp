// Bindings of the rgbd module: RGB-D odometry (OpenCV contrib rgbd inside the core).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "array_checks.hpp"
#include "holoscene/rgbd/odometry.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

void init_rgbd(py::module_& m) {
  auto sub = m.def_submodule("rgbd", "RGB-D odometry (private; use holoscene.rgbd)");
  sub.def("odometry_available", &rgbd::odometry_available, "True when built with OpenCV's rgbd module.");
  py::class_<rgbd::RgbdOdometryConfig>(sub, "RgbdOdometryConfig", "Settings of RgbdOdometry (holoscene/rgbd/odometry.hpp).")
      .def(py::init<>())
      .def_readwrite("method", &rgbd::RgbdOdometryConfig::method)
      .def_readwrite("min_depth", &rgbd::RgbdOdometryConfig::min_depth)
      .def_readwrite("max_depth", &rgbd::RgbdOdometryConfig::max_depth)
      .def_readwrite("max_depth_diff", &rgbd::RgbdOdometryConfig::max_depth_diff)
      .def_readwrite("max_points_part", &rgbd::RgbdOdometryConfig::max_points_part)
      .def_readwrite("keyframe_translation", &rgbd::RgbdOdometryConfig::keyframe_translation)
      .def_readwrite("keyframe_rotation_deg", &rgbd::RgbdOdometryConfig::keyframe_rotation_deg);
  py::class_<rgbd::RgbdOdometry>(sub, "RgbdOdometry", "Frame-to-keyframe RGB-D odometry; poses T_first_cam.")
      .def(py::init([](const Eigen::Matrix3d& K, const rgbd::RgbdOdometryConfig& cfg) {
             return as_os_error([&] { return std::make_unique<rgbd::RgbdOdometry>(K, cfg); });
           }),
           py::arg("K"), py::arg("config"))
      .def(
          "track",
          [](rgbd::RgbdOdometry& self, const py::array& grey, const py::array& depth) {
            require_dtype<uint8_t>(grey, "grey");
            require_ndim(grey, "grey", {2}, "(H, W)");
            require_nonempty(grey, "grey");
            require_c_contiguous(grey, "grey");
            require_dtype<float>(depth, "depth");
            require_ndim(depth, "depth", {2}, "(H, W)");
            require_c_contiguous(depth, "depth");
            if (depth.shape(0) != grey.shape(0) || depth.shape(1) != grey.shape(1))
              throw py::value_error("depth must have the grey image's shape " + shape_str(grey) + ", got " + shape_str(depth));
            const int h = static_cast<int>(grey.shape(0)), w = static_cast<int>(grey.shape(1));
            const cv::Mat g(h, w, CV_8UC1, const_cast<void*>(grey.data()));
            const cv::Mat d(h, w, CV_32FC1, const_cast<void*>(depth.data()));
            bool ok = false, kf = false;
            Eigen::Matrix4d T;
            {
              py::gil_scoped_release release;
              T = self.track(g, d, &ok, &kf);
            }
            return py::make_tuple(T, ok, kf);
          },
          py::arg("grey"), py::arg("depth"), "Adds a frame: (T_first_cam 4x4, aligned, new keyframe).")
      .def_property_readonly("frames", &rgbd::RgbdOdometry::frames)
      .def_property_readonly("keyframes", &rgbd::RgbdOdometry::keyframes);
}

}  // namespace holoscene::bindings
