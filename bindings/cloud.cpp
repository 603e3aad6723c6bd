// Bindings of the cloud module: object boxes from depth and gravity from depth (PCL stays inside the core).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "array_checks.hpp"
#include "holoscene/cloud/gravity.hpp"
#include "holoscene/cloud/object_box.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

cv::Mat wrap_depth(const py::array& depth) {
  require_dtype<float>(depth, "depth");
  require_ndim(depth, "depth", {2}, "(H, W)");
  require_nonempty(depth, "depth");
  require_c_contiguous(depth, "depth");
  return cv::Mat(static_cast<int>(depth.shape(0)), static_cast<int>(depth.shape(1)), CV_32FC1,
                 const_cast<void*>(depth.data()));
}

template <int R, int C>
Eigen::Matrix<double, R, C> to_matrix(const py::array& a, const char* name) {
  require_dtype<double>(a, name);
  if (a.ndim() != 2 || a.shape(0) != R || a.shape(1) != C)
    throw py::value_error(std::string(name) + " must have shape (" + std::to_string(R) + ", " + std::to_string(C) +
                          "), got " + shape_str(a));
  auto r = a.unchecked<double, 2>();
  Eigen::Matrix<double, R, C> M;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) M(i, j) = r(i, j);
  return M;
}

}  // namespace

void init_cloud(py::module_& m) {
  auto sub = m.def_submodule("cloud", "3D boxes and gravity from RGB-D frames (private; use holoscene.cloud)");

  py::class_<cloud::ObjectBoxConfig>(sub, "ObjectBoxConfig", "Settings of fit_object_boxes (holoscene/cloud/object_box.hpp).")
      .def(py::init<>())
      .def_readwrite("max_points", &cloud::ObjectBoxConfig::max_points)
      .def_readwrite("min_depth", &cloud::ObjectBoxConfig::min_depth)
      .def_readwrite("max_depth", &cloud::ObjectBoxConfig::max_depth)
      .def_readwrite("outlier_neighbours", &cloud::ObjectBoxConfig::outlier_neighbours)
      .def_readwrite("outlier_stddev", &cloud::ObjectBoxConfig::outlier_stddev)
      .def_readwrite("cluster_tolerance", &cloud::ObjectBoxConfig::cluster_tolerance)
      .def_readwrite("cluster_spacing", &cloud::ObjectBoxConfig::cluster_spacing)
      .def_readwrite("min_cluster_points", &cloud::ObjectBoxConfig::min_cluster_points)
      .def_readwrite("plane_band", &cloud::ObjectBoxConfig::plane_band)
      .def_readwrite("min_plane_fraction", &cloud::ObjectBoxConfig::min_plane_fraction)
      .def_readwrite("centre_fraction", &cloud::ObjectBoxConfig::centre_fraction)
      .def_readwrite("one_owner", &cloud::ObjectBoxConfig::one_owner)
      .def_readwrite("refit_bridge", &cloud::ObjectBoxConfig::refit_bridge)
      .def_readwrite("floor_fraction", &cloud::ObjectBoxConfig::floor_fraction)
      .def_readwrite("max_walls", &cloud::ObjectBoxConfig::max_walls)
      .def_readwrite("wall_min_fraction", &cloud::ObjectBoxConfig::wall_min_fraction)
      .def_readwrite("wall_band", &cloud::ObjectBoxConfig::wall_band)
      .def_readwrite("wall_band_quadratic", &cloud::ObjectBoxConfig::wall_band_quadratic)
      .def_readwrite("wall_outside", &cloud::ObjectBoxConfig::wall_outside)
      .def_readwrite("wall_front", &cloud::ObjectBoxConfig::wall_front);

  py::class_<cloud::GravityConfig>(sub, "GravityConfig", "Settings of estimate_gravity (holoscene/cloud/gravity.hpp).")
      .def(py::init<>())
      .def_readwrite("max_points", &cloud::GravityConfig::max_points)
      .def_readwrite("min_depth", &cloud::GravityConfig::min_depth)
      .def_readwrite("max_depth", &cloud::GravityConfig::max_depth)
      .def_readwrite("distance_threshold", &cloud::GravityConfig::distance_threshold)
      .def_readwrite("max_tilt_deg", &cloud::GravityConfig::max_tilt_deg)
      .def_readwrite("max_planes", &cloud::GravityConfig::max_planes)
      .def_readwrite("min_inlier_fraction", &cloud::GravityConfig::min_inlier_fraction)
      .def_readwrite("iterations", &cloud::GravityConfig::iterations)
      .def_readwrite("seed", &cloud::GravityConfig::seed);

  sub.def(
      "fit_object_boxes",
      [](const py::array& depth, const py::object& rgb, const py::array& K, const py::array& T_world_cam,
         const py::array& boxes, const cloud::ObjectBoxConfig& config) {
        const cv::Mat d = wrap_depth(depth);
        cv::Mat c;
        py::array rgb_arr;
        if (!rgb.is_none()) {
          rgb_arr = rgb.cast<py::array>();
          require_image_u8(rgb_arr, "rgb");
          if (rgb_arr.ndim() != 3 || rgb_arr.shape(0) != depth.shape(0) || rgb_arr.shape(1) != depth.shape(1))
            throw py::value_error("rgb must have shape (" + std::to_string(depth.shape(0)) + ", " +
                                  std::to_string(depth.shape(1)) + ", 3) like depth, got " + shape_str(rgb_arr));
          c = cv::Mat(d.rows, d.cols, CV_8UC3, const_cast<void*>(rgb_arr.data()));
        }
        const Eigen::Matrix3d Km = to_matrix<3, 3>(K, "K");
        const Eigen::Matrix4d T = to_matrix<4, 4>(T_world_cam, "T_world_cam");
        require_points(boxes, "boxes", 4);
        auto b = boxes.unchecked<double, 2>();
        std::vector<Eigen::Vector4d> bv(static_cast<std::size_t>(boxes.shape(0)));
        for (py::ssize_t i = 0; i < boxes.shape(0); ++i) bv[i] = Eigen::Vector4d(b(i, 0), b(i, 1), b(i, 2), b(i, 3));
        std::vector<cloud::ObjectBox> res;
        {
          py::gil_scoped_release release;
          res = cloud::fit_object_boxes(d, c, Km, T, bv, config);
        }
        const py::ssize_t n = static_cast<py::ssize_t>(res.size());
        py::array_t<bool> valid(n);
        py::array_t<double> center({n, py::ssize_t(3)}), size({n, py::ssize_t(3)}), rgbm({n, py::ssize_t(3)});
        py::array_t<double> yaw(n);
        py::array_t<std::int64_t> points(n);
        auto vv = valid.mutable_unchecked<1>();
        auto cc = center.mutable_unchecked<2>(), ss = size.mutable_unchecked<2>(), rr = rgbm.mutable_unchecked<2>();
        auto yy = yaw.mutable_unchecked<1>();
        auto pp = points.mutable_unchecked<1>();
        for (py::ssize_t i = 0; i < n; ++i) {
          vv(i) = res[i].valid, yy(i) = res[i].yaw, pp(i) = res[i].points;
          for (int k = 0; k < 3; ++k) cc(i, k) = res[i].center[k], ss(i, k) = res[i].size[k], rr(i, k) = res[i].mean_rgb[k];
        }
        py::dict out;
        out["valid"] = valid, out["center"] = center, out["size"] = size, out["yaw"] = yaw;
        out["mean_rgb"] = rgbm, out["points"] = points;
        return out;
      },
      py::arg("depth"), py::arg("rgb"), py::arg("K"), py::arg("T_world_cam"), py::arg("boxes"), py::arg("config"),
      "Upright world boxes of the 2D boxes (N, 4): dict of valid, center, size, yaw, mean_rgb, points arrays.");

  sub.def(
      "estimate_gravity",
      [](const py::array& depth, const py::array& K, const Eigen::Vector3d& prior_up_cam, const cloud::GravityConfig& config) {
        const cv::Mat d = wrap_depth(depth);
        const Eigen::Matrix3d Km = to_matrix<3, 3>(K, "K");
        cloud::GravityEstimate e;
        {
          py::gil_scoped_release release;
          e = cloud::estimate_gravity(d, Km, prior_up_cam, config);
        }
        py::dict out;
        out["valid"] = e.valid, out["up_cam"] = e.up_cam, out["floor_height"] = e.floor_height;
        out["inlier_fraction"] = e.inlier_fraction, out["planes"] = e.planes;
        return out;
      },
      py::arg("depth"), py::arg("K"), py::arg("prior_up_cam"), py::arg("config"),
      "Up direction in the camera frame from the horizontal planes of a depth image: dict of valid, up_cam, "
      "floor_height, inlier_fraction, planes.");
}

}  // namespace holoscene::bindings
