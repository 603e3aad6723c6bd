#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <vector>

#include "array_checks.hpp"
#include "holoscene/sim/raycast.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

template <class T>
py::array_t<T> to_array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  // Move the buffer into a capsule-owned vector: no copy.
  auto* owner = new std::vector<T>(std::move(v));
  py::capsule cap(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owner->data(), cap);
}

// (N, 3) float64 origins and directions of one length N; returns N.
int require_rays(const py::array& origins, const py::array& directions) {
  require_points(origins, "origins", 3);
  require_points(directions, "directions", 3);
  if (origins.shape(0) != directions.shape(0))
    throw py::value_error("origins and directions must have the same length, got " +
                          std::to_string(origins.shape(0)) + " and " + std::to_string(directions.shape(0)));
  return static_cast<int>(origins.shape(0));
}

}  // namespace

// Bindings of the sim module (cpp/include/holoscene/sim/) are registered here.
void init_sim(py::module_& m) {
  auto sub = m.def_submodule("sim", "Ray caster over analytic primitives (private: use holoscene.sim.render)");
  using holoscene::sim::Scene;

  py::class_<Scene>(sub, "Scene")
      .def(py::init<>())
      .def("add_box", &Scene::add_box, py::arg("T_world_box"), py::arg("size"), py::arg("material"))
      .def("add_cylinder", &Scene::add_cylinder, py::arg("T_world_prim"), py::arg("radius"), py::arg("height"),
           py::arg("material"))
      .def("add_sphere", &Scene::add_sphere, py::arg("center"), py::arg("radius"), py::arg("material"))
      .def("add_plane", &Scene::add_plane, py::arg("point"), py::arg("normal"), py::arg("material"))
      .def("add_quad", &Scene::add_quad, py::arg("T_world_quad"), py::arg("width"), py::arg("height"),
           py::arg("material"))
      .def("size", &Scene::size)
      .def("build", &Scene::build, py::call_guard<py::gil_scoped_release>())
      .def("primitive", [](const Scene& s, int id) {
        const auto& p = s.primitive(id);
        py::dict d;
        d["type"] = static_cast<int>(p.type);
        d["T_world_prim"] = Eigen::Matrix4d(p.T_world_prim);
        d["params"] = Eigen::Vector3d(p.params);
        d["material"] = p.material;
        return d;
      }, py::arg("prim_id"))
      .def("bounds", [](const Scene& s, int id) {
        Eigen::Vector3d lo, hi;
        s.bounds(id, lo, hi);
        return py::make_tuple(lo, hi);
      }, py::arg("prim_id"))
      .def("cast_camera", [](Scene& s, const Eigen::Matrix3d& K, const Eigen::Matrix4d& T_world_cam, int width,
                             int height) {
        holoscene::sim::CameraHits h;
        {
          py::gil_scoped_release release;
          h = s.cast_camera(K, T_world_cam, width, height);
        }
        const py::ssize_t H = height, W = width;
        py::dict d;
        d["depth"] = to_array(std::move(h.depth), {H, W});
        d["distance"] = to_array(std::move(h.distance), {H, W});
        d["prim_id"] = to_array(std::move(h.prim_id), {H, W});
        d["material"] = to_array(std::move(h.material), {H, W});
        d["point"] = to_array(std::move(h.point), {H, W, 3});
        d["normal"] = to_array(std::move(h.normal), {H, W, 3});
        d["local"] = to_array(std::move(h.local), {H, W, 3});
        return d;
      }, py::arg("K"), py::arg("T_world_cam"), py::arg("width"), py::arg("height"))
      .def("cast_rays", [](Scene& s, const py::array& origins, const py::array& directions, double max_range) {
        const int n = require_rays(origins, directions);
        std::vector<double> dist(n);
        std::vector<int32_t> ids(n);
        const double* o = static_cast<const double*>(origins.data());
        const double* d = static_cast<const double*>(directions.data());
        {
          py::gil_scoped_release release;
          s.cast_rays(o, d, n, max_range, dist.data(), ids.data());
        }
        return py::make_tuple(to_array(std::move(dist), {n}), to_array(std::move(ids), {n}));
      }, py::arg("origins"), py::arg("directions"), py::arg("max_range"))
      .def("cast_occlusion", [](Scene& s, const py::array& origins, const py::array& directions, double max_range) {
        const int n = require_rays(origins, directions);
        std::vector<uint8_t> occ(n);
        const double* o = static_cast<const double*>(origins.data());
        const double* d = static_cast<const double*>(directions.data());
        {
          py::gil_scoped_release release;
          s.cast_occlusion(o, d, n, max_range, occ.data());
        }
        return to_array(std::move(occ), {n}).attr("astype")("bool");
      }, py::arg("origins"), py::arg("directions"), py::arg("max_range"));
}

}  // namespace holoscene::bindings
