#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "array_checks.hpp"
#include "holoscene/grid/grow_region.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/grid/octomap3d.hpp"
#include "holoscene/grid/stereo_grid.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using holoscene::grid::OccupancyGrid;
using holoscene::grid::OctoMap3D;
using holoscene::grid::OctoMapConfig;
using holoscene::grid::SensorModel;
using holoscene::grid::SensorProbabilities;

using DArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A C-contiguous float64 array of any shape (any numeric input is converted).
DArray as_matrix(const py::handle& obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a) throw py::value_error(std::string(name) + " must be array-like");
  DArray d = DArray::ensure(a);  // null (no exception) when the dtype cannot be converted
  if (!d) throw py::value_error(std::string(name) + " must be numeric, got dtype " + dtype_str(a));
  return d;
}

/// A 1-D float64 array.
DArray as_vector(const py::handle& obj, const char* name) {
  DArray d = as_matrix(obj, name);
  if (d.ndim() != 1) throw py::value_error(std::string(name) + " must have shape (N,), got " + shape_str(d));
  return d;
}

DArray as_points(const py::handle& obj, const char* name, int cols) {
  DArray d = as_matrix(obj, name);
  if (d.ndim() != 2 || d.shape(1) != cols)
    throw py::value_error(std::string(name) + " must have shape (N, " + std::to_string(cols) + "), got " + shape_str(d));
  return d;
}

template <class T>
py::array grid_view(const OccupancyGrid& g, const T* data, py::handle owner) {
  const py::ssize_t H = g.height(), W = g.width();
  py::array_t<T> out({H, W}, {py::ssize_t(sizeof(T)) * W, py::ssize_t(sizeof(T))}, data, owner);
  py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return std::move(out);
}

void insert_scan(OccupancyGrid& g, const py::handle& ranges_obj, const py::handle& angles_obj, const py::handle& T_obj,
                 double max_range) {
  DArray ranges = as_vector(ranges_obj, "ranges");
  DArray angles = as_vector(angles_obj, "angles");
  if (ranges.shape(0) != angles.shape(0))
    throw py::value_error("ranges and angles must have the same length, got " + std::to_string(ranges.shape(0)) + " and " +
                          std::to_string(angles.shape(0)));
  DArray T = as_matrix(T_obj, "T_world_sensor");
  const std::size_t n = std::size_t(ranges.shape(0));
  if (T.ndim() == 2 && T.shape(0) == 3 && T.shape(1) == 3) {
    Eigen::Matrix3d M;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) M(r, c) = T.at(r, c);
    py::gil_scoped_release nogil;
    g.insert_scan(ranges.data(), angles.data(), n, M, max_range);
  } else if (T.ndim() == 2 && T.shape(0) == 4 && T.shape(1) == 4) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) M(r, c) = T.at(r, c);
    py::gil_scoped_release nogil;
    g.insert_scan(ranges.data(), angles.data(), n, M, max_range);
  } else {
    throw py::value_error("T_world_sensor must have shape (3, 3) or (4, 4), got " + shape_str(T));
  }
}

Eigen::Vector3d vec3(const py::handle& obj, const char* name) {
  DArray a = as_matrix(obj, name);
  if (a.size() != 3) throw py::value_error(std::string(name) + " must have 3 elements, got shape " + shape_str(a));
  return Eigen::Vector3d(a.data()[0], a.data()[1], a.data()[2]);
}

py::array_t<double> to_points(std::vector<double>&& v) {
  const py::ssize_t n = py::ssize_t(v.size() / 3);
  py::array_t<double> out({n, py::ssize_t(3)});
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

}  // namespace

void init_grid(py::module_& m) {
  auto sub = m.def_submodule("grid", "Occupancy grids (2D log-odds, OctoMap 3D)");

  // The probabilities both sensor models share, bound once as their base class.
  py::class_<SensorProbabilities>(sub, "SensorProbabilities")
      .def(py::init<>())
      .def_readwrite("prob_hit", &SensorProbabilities::prob_hit)
      .def_readwrite("prob_miss", &SensorProbabilities::prob_miss)
      .def_readwrite("clamp_min", &SensorProbabilities::clamp_min)
      .def_readwrite("clamp_max", &SensorProbabilities::clamp_max)
      .def("validate", &SensorProbabilities::validate, "Raise ValueError naming the field unless the values are valid.");

  py::class_<SensorModel, SensorProbabilities>(sub, "SensorModel")
      .def(py::init<>())
      .def_readwrite("clear_no_return", &SensorModel::clear_no_return)
      .def_readwrite("min_range", &SensorModel::min_range)
      .def("validate", &SensorModel::validate, "Raise ValueError naming the field unless the model is valid.");

  py::class_<OccupancyGrid>(sub, "OccupancyGrid")
      .def(py::init([](double resolution, double width_m, double height_m, const Eigen::Vector2d& origin,
                       const SensorModel& model) { return new OccupancyGrid(resolution, width_m, height_m, origin, model); }),
           py::arg("resolution"), py::arg("width_m"), py::arg("height_m"), py::arg("origin"), py::arg("model"))
      .def_property_readonly("resolution", &OccupancyGrid::resolution)
      .def_property_readonly("width", &OccupancyGrid::width)
      .def_property_readonly("height", &OccupancyGrid::height)
      .def_property_readonly("origin", &OccupancyGrid::origin)
      .def_property_readonly("update_count", &OccupancyGrid::update_count)
      .def("log_odds", [](py::object self) {
        const auto& g = self.cast<const OccupancyGrid&>();
        return grid_view(g, g.log_odds_data(), self);
      }, "Read-only (H, W) float32 view of the log-odds cells (keeps the grid alive).")
      .def("observed", [](py::object self) {
        const auto& g = self.cast<const OccupancyGrid&>();
        return grid_view(g, g.observed_data(), self);
      }, "Read-only (H, W) uint8 view: 1 where a cell was updated at least once.")
      .def("insert_scan", &insert_scan, py::arg("ranges"), py::arg("angles"), py::arg("T_world_sensor"), py::arg("max_range"))
      .def("insert_scans", [](OccupancyGrid& g, const py::handle& ranges_obj, const py::handle& angles_obj,
                              const py::handle& T_obj, double max_range) {
        DArray ranges = as_matrix(ranges_obj, "ranges");
        if (ranges.ndim() != 2) throw py::value_error("ranges must have shape (S, N), got " + shape_str(ranges));
        const py::ssize_t S = ranges.shape(0), N = ranges.shape(1);
        DArray angles = as_matrix(angles_obj, "angles");
        const bool per_scan = angles.ndim() == 2;
        if (!((angles.ndim() == 1 && angles.shape(0) == N) || (per_scan && angles.shape(0) == S && angles.shape(1) == N)))
          throw py::value_error("angles must have shape (" + std::to_string(N) + ",) or (" + std::to_string(S) + ", " +
                                std::to_string(N) + ") to match ranges " + shape_str(ranges) + ", got " + shape_str(angles));
        DArray T = as_matrix(T_obj, "T_world_sensor");
        if (T.ndim() != 3 || T.shape(0) != S || T.shape(1) != 3 || T.shape(2) != 3)
          throw py::value_error("T_world_sensor must have shape (" + std::to_string(S) + ", 3, 3), got " + shape_str(T));
        std::vector<Eigen::Matrix3d> poses(static_cast<std::size_t>(S));
        for (py::ssize_t s = 0; s < S; ++s)
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) poses[std::size_t(s)](r, c) = T.at(s, r, c);
        py::gil_scoped_release nogil;
        g.insert_scans(ranges.data(), angles.data(), std::size_t(S), std::size_t(N), per_scan, poses.data(), max_range);
      }, py::arg("ranges"), py::arg("angles"), py::arg("T_world_sensor"), py::arg("max_range"))
      .def("insert_points", [](OccupancyGrid& g, const py::handle& pts) {
        DArray p = as_points(pts, "points", 2);
        py::gil_scoped_release nogil;
        g.insert_points(p.data(), std::size_t(p.shape(0)));
      }, py::arg("points"))
      .def("add_log_odds", [](OccupancyGrid& g, py::array_t<float, py::array::c_style | py::array::forcecast> d) {
        if (d.ndim() != 2 || d.shape(0) != g.height() || d.shape(1) != g.width())
          throw py::value_error("delta must have shape (" + std::to_string(g.height()) + ", " + std::to_string(g.width()) +
                                "), got " + shape_str(d));
        py::gil_scoped_release nogil;
        g.add_log_odds(d.data());
      }, py::arg("delta"))
      .def("assign", [](OccupancyGrid& g, py::array_t<float, py::array::c_style | py::array::forcecast> L,
                        py::array_t<uint8_t, py::array::c_style | py::array::forcecast> obs) {
        for (auto* a : {static_cast<py::array*>(&L), static_cast<py::array*>(&obs)})
          if (a->ndim() != 2 || a->shape(0) != g.height() || a->shape(1) != g.width())
            throw py::value_error("log_odds and observed must have shape (" + std::to_string(g.height()) + ", " +
                                  std::to_string(g.width()) + "), got " + shape_str(*a));
        g.assign(L.data(), obs.data());
      }, py::arg("log_odds"), py::arg("observed"))
      .def("move", [](OccupancyGrid& g, const py::handle& T_obj) {
        DArray T = as_matrix(T_obj, "T_new_old");
        if (T.ndim() != 2 || T.shape(0) != 3 || T.shape(1) != 3)
          throw py::value_error("T_new_old must have shape (3, 3), got " + shape_str(T));
        Eigen::Matrix3d M;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) M(r, c) = T.at(r, c);
        py::gil_scoped_release nogil;
        g.move(M);
      }, py::arg("T_new_old"))
      .def("clear", &OccupancyGrid::clear)
      .def("set_parallel_min_cells", &OccupancyGrid::set_parallel_min_cells, py::arg("cells"));

  sub.def("grow_region", [](py::array_t<float, py::array::c_style | py::array::forcecast> h,
                            py::array_t<uint8_t, py::array::c_style | py::array::forcecast> seeds, double max_step) {
    if (h.ndim() != 2) throw py::value_error("heights must have shape (H, W), got " + shape_str(h));
    if (seeds.ndim() != 2 || seeds.shape(0) != h.shape(0) || seeds.shape(1) != h.shape(1))
      throw py::value_error("seeds must have the shape of heights " + shape_str(h) + ", got " + shape_str(seeds));
    require_nonempty(h, "heights");
    py::array_t<uint8_t> out({h.shape(0), h.shape(1)});
    {
      const float* hp = h.data();
      const uint8_t* sp = seeds.data();
      uint8_t* op = out.mutable_data();
      const int W = int(h.shape(1)), H = int(h.shape(0));
      py::gil_scoped_release nogil;
      holoscene::grid::grow_region(hp, sp, W, H, max_step, op);
    }
    return out;
  }, py::arg("heights"), py::arg("seeds"), py::arg("max_step"));

  sub.def("stereo_grid_masses", [](py::array_t<float, py::array::c_style | py::array::forcecast> disp,
                                   py::array_t<uint8_t, py::array::c_style | py::array::forcecast> labels,
                                   const py::dict& camera, const py::dict& model, const py::dict& geometry) {
    if (disp.ndim() != 2) throw py::value_error("disparity must have shape (H, W), got " + shape_str(disp));
    if (labels.ndim() != 2 || labels.shape(0) != disp.shape(0) || labels.shape(1) != disp.shape(1))
      throw py::value_error("labels must have the shape of disparity " + shape_str(disp) + ", got " + shape_str(labels));
    auto num = [](const py::dict& d, const char* k) { return d[k].cast<double>(); };
    holoscene::grid::StereoGridParams p;
    p.focal = num(camera, "focal"), p.baseline = num(camera, "baseline"), p.cx = num(camera, "cx");
    p.cy = num(camera, "cy"), p.height = num(camera, "height"), p.pitch = num(camera, "pitch");
    p.max_range = num(camera, "max_range"), p.x_offset = num(camera, "x_offset");
    p.sigma_disparity = num(model, "sigma_disparity"), p.min_disparity = num(model, "min_disparity");
    p.n_sigma = num(model, "n_sigma"), p.max_obstacle_height = num(model, "max_obstacle_height");
    holoscene::grid::GridGeometry g;
    g.resolution = num(geometry, "resolution"), g.ox = num(geometry, "ox"), g.oy = num(geometry, "oy");
    g.width = geometry["width"].cast<int>(), g.height = geometry["height"].cast<int>();
    if (!(p.focal > 0 && p.baseline > 0 && g.resolution > 0 && g.width > 0 && g.height > 0))
      throw py::value_error("focal, baseline, resolution and the grid size must be > 0");
    py::array_t<double> occ({py::ssize_t(g.height), py::ssize_t(g.width)});
    py::array_t<uint8_t> road({py::ssize_t(g.height), py::ssize_t(g.width)});
    {
      const float* dp = disp.data();
      const uint8_t* lp = labels.data();
      double* op = occ.mutable_data();
      uint8_t* rp = road.mutable_data();
      const int H = int(disp.shape(0)), W = int(disp.shape(1));
      py::gil_scoped_release nogil;
      holoscene::grid::stereo_grid_masses(dp, lp, H, W, p, g, op, rp);
    }
    return py::make_tuple(occ, road);
  }, py::arg("disparity"), py::arg("labels"), py::arg("camera"), py::arg("model"), py::arg("geometry"),
     "(occ_w float64 (Hg, Wg), road uint8 (Hg, Wg)) of one frame's stereo grid (holoscene.grid.stereo_grid).");

  py::class_<OctoMapConfig, SensorProbabilities>(sub, "OctoMapConfig")
      .def(py::init<>())
      .def_readwrite("occupancy_threshold", &OctoMapConfig::occupancy_threshold)
      .def("validate", &OctoMapConfig::validate, "Raise ValueError naming the field unless the config is valid.");

  py::class_<OctoMap3D>(sub, "OctoMap3D")
      .def(py::init<double, const OctoMapConfig&>(), py::arg("resolution"), py::arg("config"))
      .def_static("load", [](const std::string& path) { return as_os_error([&] { return OctoMap3D::load(path); }); },
                  py::arg("path"))
      .def("read", [](OctoMap3D& o, const std::string& path) {
        as_os_error([&] {
          py::gil_scoped_release nogil;
          o.read(path);
        });
      }, py::arg("path"))
      .def("write", [](OctoMap3D& o, const std::string& path) {
        as_os_error([&] {
          py::gil_scoped_release nogil;
          o.write(path);
        });
      }, py::arg("path"))
      .def("insert_cloud", [](OctoMap3D& o, const py::handle& pts, const py::handle& origin, double max_range) {
        DArray p = as_points(pts, "points", 3);
        const Eigen::Vector3d org = vec3(origin, "sensor_origin");
        py::gil_scoped_release nogil;
        o.insert_cloud(p.data(), std::size_t(p.shape(0)), org, max_range);
      }, py::arg("points"), py::arg("sensor_origin"), py::arg("max_range"))
      .def("check_insert", [](const OctoMap3D& o, const py::handle& pts, const py::handle& origin, double max_range) {
        DArray p = as_points(pts, "points", 3);
        const Eigen::Vector3d org = vec3(origin, "sensor_origin");
        py::gil_scoped_release nogil;
        o.check_insert(p.data(), std::size_t(p.shape(0)), org, max_range);
      }, py::arg("points"), py::arg("sensor_origin"), py::arg("max_range"),
         "Raise what insert_cloud would raise for this cloud (ValueError: bad input, or the voxels and tree nodes "
         "it can add over the memory budget) without inserting it.")
      .def("insert_cloud_octomap", [](OctoMap3D& o, const py::handle& pts, const py::handle& origin, double max_range) {
        DArray p = as_points(pts, "points", 3);
        const Eigen::Vector3d org = vec3(origin, "sensor_origin");
        py::gil_scoped_release nogil;
        o.insert_cloud_octomap(p.data(), std::size_t(p.shape(0)), org, max_range);
      }, py::arg("points"), py::arg("sensor_origin"), py::arg("max_range"),
         "insert_cloud through OctoMap's own OcTree::insertPointCloud (the reference: same voxels and values).")
      .def("insert_ray", [](OctoMap3D& o, const py::handle& a, const py::handle& b, double max_range) {
        o.insert_ray(vec3(a, "origin"), vec3(b, "end"), max_range);
      }, py::arg("origin"), py::arg("end"), py::arg("max_range"))
      .def("occupancy", [](const OctoMap3D& o, const py::handle& pts) {
        DArray p = as_points(pts, "points", 3);
        std::vector<double> v;
        {
          py::gil_scoped_release nogil;
          v = o.occupancy(p.data(), std::size_t(p.shape(0)));
        }
        py::array_t<double> out(py::ssize_t(v.size()));
        std::copy(v.begin(), v.end(), out.mutable_data());
        return out;
      }, py::arg("points"))
      .def("occupied_centers", [](const OctoMap3D& o) {
        std::vector<double> v;
        {
          py::gil_scoped_release nogil;
          v = o.occupied_centers();
        }
        return to_points(std::move(v));
      })
      .def("free_centers", [](const OctoMap3D& o) {
        std::vector<double> v;
        {
          py::gil_scoped_release nogil;
          v = o.free_centers();
        }
        return to_points(std::move(v));
      })
      .def("bounds", &OctoMap3D::bounds)
      .def_property_readonly("resolution", &OctoMap3D::resolution)
      .def_property_readonly("size", &OctoMap3D::size)
      .def_property_readonly("num_leaves", &OctoMap3D::num_leaves)
      .def_property_readonly("occupancy_threshold", &OctoMap3D::occupancy_threshold)
      .def_property_readonly("config", &OctoMap3D::config);
}

}  // namespace holoscene::bindings
