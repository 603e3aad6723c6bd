// Bindings of the registration module: 2D kd-tree, ICP target, icp2d, voxel downsampling.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "../cpp/src/core/format.hpp"
#include "array_checks.hpp"
#include "holoscene/core/memory.hpp"
#include "holoscene/registration/icp2d.hpp"
#include "holoscene/registration/kdtree2d.hpp"
#include "holoscene/registration/voxel2d.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using registration::ICP2DConfig;
using registration::ICP2DResult;
using registration::ICP2DTarget;
using registration::ICPMethod;
using registration::KdTree2D;

registration::ICPMethod parse_method(const std::string& m) {
  if (m == "point_to_point") return ICPMethod::PointToPoint;
  if (m == "point_to_line") return ICPMethod::PointToLine;
  throw py::value_error("method must be 'point_to_point' or 'point_to_line', got '" + m + "'");
}

Eigen::Matrix3d to_matrix3(const py::array& a, const char* name) {
  require_dtype<double>(a, name);
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw py::value_error(std::string(name) + " must have shape (3, 3), got " + shape_str(a));
  auto r = a.unchecked<double, 2>();
  Eigen::Matrix3d T;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) T(i, j) = r(i, j);
  return T;
}

}  // namespace

void init_registration(py::module_& m) {
  auto sub = m.def_submodule("registration", "2D kd-tree and ICP scan matching (private; use holoscene.registration)");

  py::class_<KdTree2D, std::shared_ptr<KdTree2D>>(sub, "KdTree2D", "Static 2D kd-tree over (N, 2) float64 points.")
      .def(py::init([](const py::array& points, int leaf_size) {
             require_points(points, "points", 2);
             const double* p = static_cast<const double*>(points.data());
             const std::size_t n = static_cast<std::size_t>(points.shape(0));
             py::gil_scoped_release release;
             return std::make_shared<KdTree2D>(p, n, leaf_size);
           }),
           py::arg("points"), py::arg("leaf_size") = 8)
      .def("__len__", &KdTree2D::size)
      .def(
          "nearest",
          [](const KdTree2D& t, const py::array& queries, double max_distance) {
            require_points(queries, "queries", 2);
            if (!(max_distance > 0))
              throw py::value_error("max_distance must be > 0, got " + holoscene::detail::format_number(max_distance));
            const py::ssize_t q = queries.shape(0);
            py::array_t<std::int64_t> idx(q);
            py::array_t<double> dist(q);
            const double* qp = static_cast<const double*>(queries.data());
            auto* ip = idx.mutable_data();
            auto* dp = dist.mutable_data();
            const double md2 = std::isinf(max_distance) ? max_distance : max_distance * max_distance;
            {
              py::gil_scoped_release release;
              for (py::ssize_t i = 0; i < q; ++i) {
                if (!std::isfinite(qp[2 * i]) || !std::isfinite(qp[2 * i + 1])) {
                  ip[i] = -1;
                  dp[i] = std::numeric_limits<double>::infinity();
                  continue;
                }
                double d2;
                ip[i] = t.nearest(Eigen::Vector2d(qp[2 * i], qp[2 * i + 1]), &d2, md2);
                dp[i] = ip[i] >= 0 ? std::sqrt(d2) : std::numeric_limits<double>::infinity();
              }
            }
            return py::make_tuple(idx, dist);
          },
          py::arg("queries"), py::arg("max_distance") = std::numeric_limits<double>::infinity(),
          "Nearest point of every query: (index int64 (M,), distance (M,)); -1/inf when none within max_distance.")
      .def(
          "knn",
          [](const KdTree2D& t, const py::array& queries, int k) {
            require_points(queries, "queries", 2);
            if (k < 1) throw py::value_error("k must be >= 1, got " + std::to_string(k));
            const py::ssize_t q = queries.shape(0);
            holoscene::check_memory("knn of " + std::to_string(q) + " queries x k = " + std::to_string(k) +
                                        " (int64 index + float64 distance each)",
                                    double(q) * double(k) * 16.0);
            py::array_t<std::int64_t> idx({q, static_cast<py::ssize_t>(k)});
            py::array_t<double> dist({q, static_cast<py::ssize_t>(k)});
            const double* qp = static_cast<const double*>(queries.data());
            auto* ip = idx.mutable_data();
            auto* dp = dist.mutable_data();
            {
              py::gil_scoped_release release;
              for (py::ssize_t i = 0; i < q; ++i) {
                std::int64_t* ii = ip + i * k;
                double* dd = dp + i * k;
                int found = 0;
                if (std::isfinite(qp[2 * i]) && std::isfinite(qp[2 * i + 1]))
                  found = t.knn(Eigen::Vector2d(qp[2 * i], qp[2 * i + 1]), k, ii, dd);
                for (int j = 0; j < found; ++j) dd[j] = std::sqrt(dd[j]);
                for (int j = found; j < k; ++j) {
                  ii[j] = -1;
                  dd[j] = std::numeric_limits<double>::infinity();
                }
              }
            }
            return py::make_tuple(idx, dist);
          },
          py::arg("queries"), py::arg("k"),
          "k nearest points of every query, sorted: (index (M, k), distance (M, k)), -1/inf padding.");

  py::class_<ICP2DTarget, std::shared_ptr<ICP2DTarget>>(
      sub, "ICPTarget", "A prepared ICP target (kd-tree + optional PCA normals), reusable across sources.")
      .def(py::init([](const py::array& points, int normal_neighbors) {
             require_points(points, "target", 2);
             require_nonempty(points, "target");
             const double* p = static_cast<const double*>(points.data());
             const std::size_t n = static_cast<std::size_t>(points.shape(0));
             py::gil_scoped_release release;
             return std::make_shared<ICP2DTarget>(p, n, normal_neighbors);
           }),
           py::arg("points"), py::arg("normal_neighbors") = 8)
      .def("__len__", &ICP2DTarget::size)
      .def_property_readonly("has_normals", &ICP2DTarget::has_normals)
      .def("normals", [](const ICP2DTarget& t) {
        if (!t.has_normals()) throw py::value_error("this target was built without normals (normal_neighbors=0)");
        const py::ssize_t n = static_cast<py::ssize_t>(t.size());
        py::array_t<double> out({n, static_cast<py::ssize_t>(2)});
        std::copy(t.normals().begin(), t.normals().end(), out.mutable_data());
        return out;
      }, "Unit normals (N, 2).")
      .def("normal_valid", [](const ICP2DTarget& t) {
        if (!t.has_normals()) throw py::value_error("this target was built without normals (normal_neighbors=0)");
        const py::ssize_t n = static_cast<py::ssize_t>(t.size());
        py::array_t<bool> out(n);
        for (py::ssize_t i = 0; i < n; ++i) out.mutable_data()[i] = t.normal_valid(static_cast<std::size_t>(i));
        return out;
      }, "Whether each point's neighbourhood is line-like enough for a normal (N,) bool.");

  // Python's ICPConfig dataclass fills this struct field by field (same names; method as a string).
  py::class_<ICP2DConfig>(sub, "ICP2DConfig")
      .def(py::init<>())
      .def_property("method",
          [](const ICP2DConfig& c) { return std::string(c.method == ICPMethod::PointToPoint ? "point_to_point" : "point_to_line"); },
          [](ICP2DConfig& c, const std::string& m) { c.method = parse_method(m); })
      .def_readwrite("max_correspondence_distance", &ICP2DConfig::max_correspondence_distance)
      .def_readwrite("trim_fraction", &ICP2DConfig::trim_fraction)
      .def_readwrite("max_iterations", &ICP2DConfig::max_iterations)
      .def_readwrite("tolerance_translation", &ICP2DConfig::tolerance_translation)
      .def_readwrite("tolerance_rotation", &ICP2DConfig::tolerance_rotation)
      .def_readwrite("min_inlier_ratio", &ICP2DConfig::min_inlier_ratio)
      .def_readwrite("min_inliers", &ICP2DConfig::min_inliers)
      .def_readwrite("max_rmse", &ICP2DConfig::max_rmse)
      .def_readwrite("min_degeneracy", &ICP2DConfig::min_degeneracy)
      .def("validate", &ICP2DConfig::validate, "Raise ValueError naming the first field out of its range.");

  sub.def(
      "icp2d",
      [](const py::array& source, const ICP2DTarget& target, const py::array& T_init, const ICP2DConfig& c) {
        require_points(source, "source", 2);
        require_nonempty(source, "source");
        const Eigen::Matrix3d T = to_matrix3(T_init, "T_init");
        const double* sp = static_cast<const double*>(source.data());
        const std::size_t n = static_cast<std::size_t>(source.shape(0));
        ICP2DResult r;
        {
          py::gil_scoped_release release;
          r = registration::icp2d(sp, n, target, T, c);
        }
        py::dict d;
        d["T_target_source"] = r.T_target_source;
        d["iterations"] = r.iterations;
        d["inlier_ratio"] = r.inlier_ratio;
        d["rmse"] = r.rmse;
        d["converged"] = r.converged;
        d["num_inliers"] = r.num_inliers;
        d["degeneracy"] = r.degeneracy;
        d["status"] = r.status;
        return d;
      },
      py::arg("source"), py::arg("target"), py::arg("T_init"), py::arg("config"),
      "2D ICP of source (N, 2) onto a prepared ICPTarget; returns a dict of results.");

  sub.def(
      "voxel_downsample",
      [](const py::array& points, double voxel) {
        require_points(points, "points", 2);
        const double* p = static_cast<const double*>(points.data());
        const std::size_t n = static_cast<std::size_t>(points.shape(0));
        std::vector<std::size_t> keep;
        {
          py::gil_scoped_release release;
          keep = registration::voxel_first_indices(p, n, voxel);
        }
        py::array_t<double> out({static_cast<py::ssize_t>(keep.size()), static_cast<py::ssize_t>(2)});
        double* o = out.mutable_data();
        for (std::size_t j = 0; j < keep.size(); ++j) {
          o[2 * j] = p[2 * keep[j]];
          o[2 * j + 1] = p[2 * keep[j] + 1];
        }
        return out;
      },
      py::arg("points"), py::arg("voxel"),
      "The first point of every voxel-sized square cell of points (N, 2), in input order (M, 2).");
}

}  // namespace holoscene::bindings
