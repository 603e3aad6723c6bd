// Bindings of the context module: spatial relations and the particle-NBP message kernels (the geometry
// factors: context_geometry.cpp).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <string>

#include "array_checks.hpp"
#include "context_arrays.hpp"
#include "holoscene/context/mixture_product.hpp"
#include "holoscene/context/relations.hpp"
#include "modules.hpp"

namespace py = pybind11;

namespace holoscene::bindings {

namespace {

using context::PairPotential;
using context::ProductOptions;
using context::States;
using context::Vec4;

States to_states(const py::array& a, const char* name) {
  require_points(a, name, context::kStateDim);
  States s(a.shape(0), context::kStateDim);
  std::copy_n(static_cast<const double*>(a.data()), a.size(), s.data());
  return s;
}

Vec4 to_vec4(const py::array& a, const char* name) { return to_vector(a, name, context::kStateDim); }

ProductOptions options(int particles, int votes, const py::array& sigma, bool exact, int proposals, std::uint64_t seed) {
  ProductOptions o;
  o.particles = particles;
  o.votes = votes;
  o.sigma = to_vec4(sigma, "sigma");
  o.exact = exact;
  o.proposals = proposals;
  o.seed = seed;
  return o;
}

}  // namespace

void init_context(py::module_& m) {
  auto sub = m.def_submodule("context", "Particle-NBP kernels of the context model (private; use holoscene.context)");

  sub.def(
      "relation_of_boxes",
      [](const py::array& a, const py::array& b, double contain) {
        const Vec4 va = to_vec4(a, "a"), vb = to_vec4(b, "b");
        return static_cast<int>(context::relation_of_boxes(va.data(), vb.data(), contain));
      },
      py::arg("a"), py::arg("b"), py::arg("contain") = 0.8,
      "Relation of box a to box b ([x0, y0, x1, y1]): 0 inside, 1 around, 2 above, 3 below, 4 beside.");

  py::class_<PairPotential>(sub, "PairPotential", "What two linked classes a, b learned about each other.")
      .def(py::init([](const py::array& lo_ab, const py::array& hi_ab, const py::array& lo_ba, const py::array& hi_ba,
                       const py::array& relation_ab, double cooccurrence, double volume_a, double volume_b,
                       double outlier, const py::object& box_lo, const py::object& box_hi) {
             PairPotential p;
             p.lo_ab = to_vec4(lo_ab, "lo_ab");
             p.hi_ab = to_vec4(hi_ab, "hi_ab");
             p.lo_ba = to_vec4(lo_ba, "lo_ba");
             p.hi_ba = to_vec4(hi_ba, "hi_ba");
             const Eigen::VectorXd r = to_vector(relation_ab, "relation_ab", context::kNumRelations);
             for (int i = 0; i < context::kNumRelations; ++i) {
               if (!(r[i] >= 0)) throw py::value_error("relation_ab must be >= 0, got " + std::to_string(r[i]));
               p.relation_ab[static_cast<std::size_t>(i)] = r[i];
             }
             if (!(cooccurrence >= 0 && cooccurrence <= 1))
               throw py::value_error("cooccurrence must be in [0, 1], got " + std::to_string(cooccurrence));
             if (!(volume_a > 0 && volume_b > 0))
               throw py::value_error("volume_a and volume_b must be > 0, got " + std::to_string(volume_a) + " and " +
                                     std::to_string(volume_b));
             if (!(outlier >= 0 && outlier <= 1))
               throw py::value_error("outlier must be in [0, 1], got " + std::to_string(outlier));
             p.outlier = outlier;
             if (!box_lo.is_none()) p.box_lo = to_vec4(box_lo.cast<py::array>(), "box_lo");
             if (!box_hi.is_none()) p.box_hi = to_vec4(box_hi.cast<py::array>(), "box_hi");
             for (int d = 0; d < context::kStateDim; ++d)
               if (!(p.box_lo[d] < p.box_hi[d])) throw py::value_error("box_lo must be < box_hi in every dimension");
             p.cooccurrence = cooccurrence;
             p.volume_a = volume_a;
             p.volume_b = volume_b;
             return p;
           }),
           py::arg("lo_ab"), py::arg("hi_ab"), py::arg("lo_ba"), py::arg("hi_ba"), py::arg("relation_ab"),
           py::arg("cooccurrence"), py::arg("volume_a"), py::arg("volume_b"), py::arg("outlier") = 0.0,
           py::arg("box_lo") = py::none(), py::arg("box_hi") = py::none());

  sub.def(
      "sample_votes",
      [](const py::array& particles, const py::array& lo, const py::array& hi, int votes, std::uint64_t seed) {
        const States x = to_states(particles, "particles");
        const Vec4 l = to_vec4(lo, "lo"), h = to_vec4(hi, "hi");
        States v;
        {
          py::gil_scoped_release release;
          v = context::sample_votes(x, l, h, votes, seed);
        }
        return v;
      },
      py::arg("particles"), py::arg("lo"), py::arg("hi"), py::arg("votes"), py::arg("seed"),
      "(N k, 4) stratified votes particle + offset, offset in [lo, hi].");

  sub.def(
      "pair_product",
      [](const py::array& xa, const py::array& wa, const py::array& xb, const py::array& wb, const PairPotential& pot,
         int particles, int votes, const py::array& sigma, bool exact, int proposals, std::uint64_t seed) {
        const States a = to_states(xa, "xa"), b = to_states(xb, "xb");
        const Eigen::VectorXd va = to_vector(wa, "wa", a.rows()), vb = to_vector(wb, "wb", b.rows());
        const ProductOptions o = options(particles, votes, sigma, exact, proposals, seed);
        context::ProductResult r;
        {
          py::gil_scoped_release release;
          r = context::pair_product(a, va, b, vb, pot, o);
        }
        py::dict d;
        d["index_a"] = py::array_t<int>(static_cast<py::ssize_t>(r.index_a.size()), r.index_a.data());
        d["index_b"] = py::array_t<int>(static_cast<py::ssize_t>(r.index_b.size()), r.index_b.data());
        d["weight"] = py::array_t<double>(static_cast<py::ssize_t>(r.weight.size()), r.weight.data());
        d["best"] = py::make_tuple(r.best_a, r.best_b);
        d["best_weight"] = r.best_weight;
        d["mass"] = r.mass;
        return d;
      },
      py::arg("xa"), py::arg("wa"), py::arg("xb"), py::arg("wb"), py::arg("potential"), py::arg("particles"),
      py::arg("votes"), py::arg("sigma"), py::arg("exact"), py::arg("proposals"), py::arg("seed"),
      "Product of two children's messages into at most `particles` pair particles: dict index_a, index_b, "
      "weight, best, best_weight, mass.");

  sub.def(
      "context_factor",
      [](const py::array& targets, const py::array& sources, const py::array& ws, const PairPotential& pot, int votes,
         const py::array& sigma, std::uint64_t seed) {
        const States t = to_states(targets, "targets"), s = to_states(sources, "sources");
        const Eigen::VectorXd w = to_vector(ws, "ws", s.rows());
        const ProductOptions o = options(1, votes, sigma, true, 1, seed);
        Eigen::VectorXd f;
        {
          py::gil_scoped_release release;
          f = context::context_factor(t, s, w, pot, o);
        }
        return f;
      },
      py::arg("targets"), py::arg("sources"), py::arg("ws"), py::arg("potential"), py::arg("votes"), py::arg("sigma"),
      py::arg("seed"), "Top-down context factor of each target state given a linked class's weighted particles.");

  init_context_geometry(sub);
}

}  // namespace holoscene::bindings
