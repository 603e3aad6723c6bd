// Bindings of the context model's scene-geometry and containment factors and its score rule.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>

#include "array_checks.hpp"
#include "context_arrays.hpp"
#include "holoscene/context/geometry.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using context::GeometryModel;

context::Boxes boxes_of(const py::array& a) {
  require_points(a, "boxes", 4);
  context::Boxes b(a.shape(0), 4);
  std::copy_n(static_cast<const double*>(a.data()), a.size(), b.data());
  return b;
}

std::vector<Eigen::VectorXd> rows_of(const std::vector<py::object>& rows, const char* name) {
  std::vector<Eigen::VectorXd> out;
  for (const py::object& r : rows)
    out.push_back(r.is_none() ? Eigen::VectorXd() : to_vector(r.cast<py::array>(), name, -1));
  return out;
}

py::array_t<double> to_numpy(const Eigen::VectorXd& v) { return py::array_t<double>(v.size(), v.data()); }

}  // namespace

void init_context_geometry(py::module_& sub) {
  sub.attr("R_LO") = context::kRLo;
  sub.attr("R_HI") = context::kRHi;
  sub.attr("R_BINS") = context::kRBins;
  sub.attr("CONT_BINS") = context::kContBins;
  sub.attr("MIN_FOOT") = context::kMinFoot;

  py::class_<GeometryModel>(sub, "GeometryModel", "A learned geometry model over class indices 0 .. C-1.")
      .def(py::init([](double mean, double std, const std::vector<py::object>& r_prob, const py::array& r_any,
                       const std::vector<bool>& ground, const std::vector<py::object>& cont_prob) {
             GeometryModel g;
             g.horizon_mean = mean, g.horizon_std = std;
             g.r_prob = rows_of(r_prob, "r_prob");
             g.r_any = to_vector(r_any, "r_any", -1);
             g.ground = ground;
             g.cont_prob = rows_of(cont_prob, "cont_prob");
             g.check();  // std::invalid_argument: ValueError
             return g;
           }),
           py::arg("horizon_mean"), py::arg("horizon_std"), py::arg("r_prob"), py::arg("r_any"), py::arg("ground"),
           py::arg("cont_prob"),
           "r_prob / cont_prob: per class an array of probabilities or None (no factor); ground: per class.");

  sub.def(
      "containment",
      [](const py::array& boxes, const std::vector<int>& rank) {
        const context::Boxes b = boxes_of(boxes);
        Eigen::VectorXd c;
        {
          py::gil_scoped_release release;
          c = context::containment(b, rank);
        }
        return to_numpy(c);
      },
      py::arg("boxes"), py::arg("rank") = std::vector<int>{},
      "(N,) largest fraction of each box's area inside another (with rank: inside a better-ranked one).");

  sub.def(
      "geometry_factors",
      [](const GeometryModel& g, const py::array& boxes, const std::vector<int>& cls, const py::array& scores,
         double height, double outlier, int grid) {
        const context::Boxes b = boxes_of(boxes);
        const Eigen::VectorXd s = to_vector(scores, "scores", b.rows());
        context::GeometryFactors f;
        {
          py::gil_scoped_release release;
          f = context::geometry_factors(g, b, cls, s, height, outlier, grid);
        }
        return py::make_tuple(to_numpy(f.geometry), to_numpy(f.containment), f.horizon);
      },
      py::arg("model"), py::arg("boxes"), py::arg("classes"), py::arg("scores"), py::arg("height"),
      py::arg("outlier"), py::arg("grid") = 81,
      "(geometry factors, containment factors, posterior mean horizon row) of a frame's detections.");

  sub.def(
      "rescore",
      [](const py::array& scores, const py::array& lr, const py::array& f_geo, const py::array& f_cont,
         const std::vector<bool>& calibrated, const py::array& params, double beta) {
        const Eigen::VectorXd s = to_vector(scores, "scores", -1);
        const py::ssize_t n = s.size();
        const Eigen::VectorXd l = to_vector(lr, "lr", n), g = to_vector(f_geo, "f_geo", n),
                              c = to_vector(f_cont, "f_cont", n);
        require_points(params, "params", 5);
        if (params.shape(0) != n || static_cast<py::ssize_t>(calibrated.size()) != n)
          throw py::value_error("params and calibrated must have one row per score");
        const double* p = static_cast<const double*>(params.data());
        Eigen::VectorXd out(n), ratio(n);
        {
          py::gil_scoped_release release;
          for (py::ssize_t i = 0; i < n; ++i) {
            const double* q = p + 5 * i;
            const context::ScoreModel m{calibrated[std::size_t(i)], q[0], q[1], q[2], q[3], q[4]};
            const context::Rescored r = context::rescore(s[i], l[i], g[i], c[i], m, beta);
            out[i] = r.score, ratio[i] = r.ratio;
          }
        }
        return py::make_tuple(to_numpy(out), to_numpy(ratio));
      },
      py::arg("scores"), py::arg("lr"), py::arg("f_geo"), py::arg("f_cont"), py::arg("calibrated"), py::arg("params"),
      py::arg("beta"),
      "(new scores, context factors) of detections: params (N, 5) = a, b, c, d, e of each calibrated one.");
}

}  // namespace holoscene::bindings
