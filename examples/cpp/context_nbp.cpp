// The tree walk of holoscene.context.nbp.run_nbp over the core's message kernels (see context_nbp.hpp).
// Sums and orders follow the Python code step by step, so that the beliefs come out bit-identical.
#include "context_nbp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "frame_io.hpp"

namespace nbp {

int Model::index(const std::string& c) const {
  const auto it = std::find(classes.begin(), classes.end(), c);
  return it == classes.end() ? -1 : static_cast<int>(it - classes.begin());
}

static ctx::Vec4 vec4(const std::vector<double>& v) {
  if (v.size() != ctx::kStateDim) throw std::invalid_argument("frame.json: context: a state vector needs 4 numbers");
  return ctx::Vec4(v[0], v[1], v[2], v[3]);
}

Model read_model(const cv::FileNode& node) {
  using namespace frame_io;
  Model m;
  need(node, "classes") >> m.classes;
  const std::size_t n = m.classes.size();
  for (const cv::FileNode& mg : need(node, "merges")) {
    Model::Merge x;
    std::vector<std::string> link;
    mg["left"] >> x.left;
    mg["right"] >> x.right;
    mg["link"] >> link;
    x.a = link.at(0), x.b = link.at(1);
    m.merges.push_back(x);
  }
  m.cooccurrence = rows(node, "cooccurrence");
  const auto lo = need(node, "offset_lo"), hi = need(node, "offset_hi"), rel = need(node, "relation");
  const auto phi = rows(node, "phi");
  const std::vector<double> volume = numbers(node, "volume");
  const ctx::Vec4 box_lo = vec4(numbers(node, "box_lo")), box_hi = vec4(numbers(node, "box_hi"));
  const double outlier = m.outlier = number(node, "outlier");
  // As holoscene.context.nbp.pair_potential(P, a, b): offsets of b - a and of a - b, P(relation of a to b).
  m.potential.assign(n, std::vector<ctx::PairPotential>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      ctx::PairPotential& p = m.potential[i][j];
      std::vector<double> v;
      lo[int(i)][int(j)] >> v, p.lo_ab = vec4(v);
      hi[int(i)][int(j)] >> v, p.hi_ab = vec4(v);
      lo[int(j)][int(i)] >> v, p.lo_ba = vec4(v);
      hi[int(j)][int(i)] >> v, p.hi_ba = vec4(v);
      rel[int(i)][int(j)] >> v;
      std::copy_n(v.begin(), ctx::kNumRelations, p.relation_ab.begin());
      p.cooccurrence = phi[i][j];
      p.volume_a = volume[i], p.volume_b = volume[j];
      p.outlier = outlier, p.box_lo = box_lo, p.box_hi = box_hi;
    }
  m.options.particles = static_cast<int>(number(node, "particles"));
  m.options.votes = static_cast<int>(number(node, "votes"));
  m.options.sigma = vec4(numbers(node, "sigma"));
  m.options.exact = static_cast<int>(need(node, "exact")) != 0;
  m.options.proposals = static_cast<int>(number(node, "proposals"));
  m.context_weight = number(node, "context_weight");
  m.seed = static_cast<std::uint64_t>(number(node, "seed"));
  m.use_geometry = static_cast<int>(need(node, "use_geometry")) != 0;
  m.use_containment = static_cast<int>(need(node, "use_containment")) != 0;
  for (const auto& c : rows(node, "calibration")) {  // [calibrated, a, b, c, d, e] per class
    if (c.size() != 6) throw std::invalid_argument("frame.json: context: calibration rows need 6 numbers");
    m.calibration.push_back({c[0] != 0, c[1], c[2], c[3], c[4], c[5]});
  }
  if (m.calibration.size() != n) throw std::invalid_argument("frame.json: context: one calibration row per class");
  const cv::FileNode geo = node["geometry"];
  if (!geo.empty()) {  // absent in a version 1 model
    m.has_geometry = true;
    const std::vector<double> hz = numbers(geo, "horizon");
    if (hz.size() != 2) throw std::invalid_argument("frame.json: context: geometry horizon needs 2 numbers");
    ctx::GeometryModel& g = m.geometry;
    g.horizon_mean = hz[0], g.horizon_std = hz[1];
    const std::vector<double> any = numbers(geo, "r_any");
    g.r_any = Eigen::Map<const Eigen::VectorXd>(any.data(), Eigen::Index(any.size()));
    for (const auto& key : {"r_prob", "cont_prob"})
      for (const auto& r : rows(geo, key))
        (key == std::string("r_prob") ? g.r_prob : g.cont_prob)
            .push_back(Eigen::Map<const Eigen::VectorXd>(r.data(), Eigen::Index(r.size())));
    for (const double x : numbers(geo, "ground")) g.ground.push_back(x != 0);
    g.check();
    if (g.r_prob.size() != n) throw std::invalid_argument("frame.json: context: geometry needs one row per class");
  }
  return m;
}

// numpy.sum of a float64 vector: numpy's pairwise summation (8 accumulators per block of up to 128 values).
static double numpy_pairwise(const double* a, std::size_t n) {
  if (n < 8) {
    double s = 0.0;
    for (std::size_t i = 0; i < n; ++i) s += a[i];
    return s;
  }
  if (n <= 128) {
    double r[8];
    std::copy_n(a, 8, r);
    std::size_t i = 8;
    for (; i < n - n % 8; i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) s += a[i];
    return s;
  }
  std::size_t n2 = n / 2;
  n2 -= n2 % 8;
  return numpy_pairwise(a, n2) + numpy_pairwise(a + n2, n - n2);
}

static double numpy_sum(const std::vector<double>& v) { return numpy_pairwise(v.data(), v.size()); }

// Identical particles (resampling repeats them) merged, weights summed in particle order; rows sorted
// lexicographically as numpy.unique(axis=0) does. Without duplicates the belief stays as it is.
static Belief merge_duplicates(const Belief& b) {
  const std::size_t n = b.weight.size();
  auto row = [&](std::size_t p) {
    std::vector<long> r;
    for (const auto& idx : b.index) r.push_back(idx[p]);
    return r;
  };
  std::map<std::vector<long>, std::size_t> slot;
  for (std::size_t p = 0; p < n; ++p) slot.emplace(row(p), 0);
  if (slot.size() == n) return b;
  Belief out{b.classes, std::vector<std::vector<long>>(b.classes.size()), std::vector<double>(slot.size(), 0.0)};
  std::size_t k = 0;
  for (auto& [r, s] : slot) {
    s = k++;
    for (std::size_t c = 0; c < r.size(); ++c) out.index[c].push_back(r[c]);
  }
  for (std::size_t p = 0; p < n; ++p) out.weight[slot[row(p)]] += b.weight[p];
  return out;
}

static int find(const std::vector<std::string>& v, const std::string& c) {
  const auto it = std::find(v.begin(), v.end(), c);
  return it == v.end() ? -1 : static_cast<int>(it - v.begin());
}

Result infer(const Model& model, const std::vector<Detection>& dets, double width, double height) {
  // Detections per class (input order) and their states (cu, cv, log h, log b), as box_states does.
  std::map<std::string, std::vector<int>> rows;
  for (std::size_t i = 0; i < dets.size(); ++i)
    if (model.index(dets[i].category) >= 0) rows[dets[i].category].push_back(static_cast<int>(i));
  std::map<std::string, ctx::States> states;
  for (const auto& [c, r] : rows) {
    ctx::States s(static_cast<Eigen::Index>(r.size()), ctx::kStateDim);
    for (std::size_t k = 0; k < r.size(); ++k) {
      const Eigen::Vector4d& b = dets[r[k]].box;
      const double bw = std::max(b[2] - b[0], 1e-3), bh = std::max(b[3] - b[1], 1e-3);
      s.row(Eigen::Index(k)) << (b[0] + b[2]) / (2 * width), (b[1] + b[3]) / (2 * height), std::log(bh / height),
          std::log(bw / width);
    }
    states[c] = s;
  }
  auto gather = [&](const std::string& c, const std::vector<long>& idx) {
    ctx::States x(static_cast<Eigen::Index>(idx.size()), ctx::kStateDim);
    for (std::size_t p = 0; p < idx.size(); ++p) x.row(Eigen::Index(p)) = states.at(c).row(idx[p]);
    return x;
  };
  auto weights = [](const std::vector<double>& w) {
    return Eigen::Map<const Eigen::VectorXd>(w.data(), Eigen::Index(w.size()));
  };

  // Leaves: one particle per detection, weighted by its score (normalised).
  std::map<std::vector<std::string>, Belief> beliefs;  // the live nodes that have detections
  for (const auto& [c, r] : rows) {
    if (static_cast<int>(r.size()) > model.options.particles)
      throw std::invalid_argument("context: " + std::to_string(r.size()) + " " + c +
                                  " detections, more than particles");
    Belief b{{c}, {{}}, {}};
    for (std::size_t k = 0; k < r.size(); ++k) {
      b.index[0].push_back(long(k));
      b.weight.push_back(std::max(dets[r[k]].score, 1e-6));
    }
    const double total = numpy_sum(b.weight);
    for (double& w : b.weight) w /= total;
    beliefs[{c}] = b;
  }
  // Bottom-up: every merge multiplies its children's messages into pair particles.
  Result res;
  std::vector<std::pair<std::string, std::string>> links;
  for (std::size_t m = 0; m < model.merges.size(); ++m) {
    const Model::Merge& mg = model.merges[m];
    std::vector<std::string> node = mg.left;
    node.insert(node.end(), mg.right.begin(), mg.right.end());
    const auto il = beliefs.find(mg.left), ir = beliefs.find(mg.right);
    if (il == beliefs.end() || ir == beliefs.end()) {  // a child without detections passes its sibling up
      if (il != beliefs.end()) beliefs[node] = il->second;
      if (ir != beliefs.end()) beliefs[node] = ir->second;
      beliefs.erase(mg.left), beliefs.erase(mg.right);
      continue;
    }
    const Belief ba = il->second, bb = ir->second;
    beliefs.erase(mg.left), beliefs.erase(mg.right);
    std::string a = mg.a, b = mg.b;
    if (find(ba.classes, a) < 0 || find(bb.classes, b) < 0) {  // the learned link is absent: the best present pair
      std::tuple<double, int, int> best{-1.0, 0, 0};
      for (const auto& x : ba.classes)
        for (const auto& y : bb.classes) {
          const int i = model.index(x), j = model.index(y);
          const std::tuple<double, int, int> key{model.cooccurrence[i][j], -i, -j};
          if (std::get<0>(best) < 0 || key > best) best = key, a = x, b = y;
        }
    }
    links.emplace_back(a, b);
    ctx::ProductOptions opt = model.options;
    opt.seed = model.seed * 1000003 + m;
    const ctx::ProductResult r = ctx::pair_product(gather(a, ba.index[find(ba.classes, a)]), weights(ba.weight),
                                                   gather(b, bb.index[find(bb.classes, b)]), weights(bb.weight),
                                                   model.potential[model.index(a)][model.index(b)], opt);
    Belief parent{ba.classes, {}, r.weight};
    parent.classes.insert(parent.classes.end(), bb.classes.begin(), bb.classes.end());
    for (const auto& idx : ba.index) {
      parent.index.emplace_back();
      for (int p : r.index_a) parent.index.back().push_back(idx[p]);
    }
    for (const auto& idx : bb.index) {
      parent.index.emplace_back();
      for (int p : r.index_b) parent.index.back().push_back(idx[p]);
    }
    beliefs[node] = merge_duplicates(parent);
    res.configuration.clear();
    for (std::size_t k = 0; k < ba.classes.size(); ++k) res.configuration[ba.classes[k]] = int(ba.index[k][r.best_a]);
    for (std::size_t k = 0; k < bb.classes.size(); ++k) res.configuration[bb.classes[k]] = int(bb.index[k][r.best_b]);
  }
  // Top-down: each detection scored against the root's marginal of every class linked to its own.
  std::map<std::string, Eigen::VectorXd> ratio;
  for (const auto& [c, s] : states) ratio[c] = Eigen::VectorXd::Ones(s.rows());
  if (!beliefs.empty()) {
    res.has_root = true;
    res.root = beliefs.begin()->second;  // one live node is left: the root (or the only class present)
    const Belief& root = res.root;
    if (links.empty()) {
      const auto best = std::max_element(root.weight.begin(), root.weight.end()) - root.weight.begin();
      res.configuration = {{root.classes[0], int(root.index[0][best])}};
    }
    for (std::size_t k = 0; k < links.size(); ++k) {
      const auto [a, b] = links[k];
      for (const auto& [t, s] : {std::pair{a, b}, std::pair{b, a}}) {
        std::map<long, double> marginal;  // distinct detections of s (sorted) with their summed weights
        const auto& idx = root.index[find(root.classes, s)];
        for (std::size_t p = 0; p < idx.size(); ++p) marginal.emplace(idx[p], 0.0);
        for (std::size_t p = 0; p < idx.size(); ++p) marginal[idx[p]] += root.weight[p];
        std::vector<long> ids;
        std::vector<double> ws;
        for (const auto& [i, w] : marginal) ids.push_back(i), ws.push_back(w);
        ctx::ProductOptions opt = model.options;
        opt.particles = 1, opt.exact = true, opt.proposals = 1;  // as the binding's context_factor
        opt.seed = model.seed * 7919 + 2 * k + (t == b);
        const Eigen::VectorXd f = ctx::context_factor(states.at(t), gather(s, ids), weights(ws),
                                                      model.potential[model.index(t)][model.index(s)], opt);
        ratio[t] = ratio[t].cwiseProduct(f);
      }
    }
  }
  // The geometry / containment factors of all detections, then each one's score model (ContextModel.infer).
  const std::size_t n = dets.size();
  Eigen::VectorXd f_geo = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(n)), f_cont = f_geo;
  if (model.has_geometry && (model.use_geometry || model.use_containment) && n) {
    ctx::Boxes boxes(static_cast<Eigen::Index>(n), 4);
    std::vector<int> cls(n);
    Eigen::VectorXd scores(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) {
      boxes.row(Eigen::Index(i)) = dets[i].box.transpose();
      cls[i] = model.index(dets[i].category);
      scores[Eigen::Index(i)] = dets[i].score;
    }
    const ctx::GeometryFactors f =
        ctx::geometry_factors(model.geometry, boxes, cls, scores, height, model.outlier);
    if (model.use_geometry) f_geo = f.geometry;
    if (model.use_containment) f_cont = f.containment;
    res.horizon = f.horizon;
  }
  res.ratio.assign(n, 1.0);
  res.score.resize(n);
  for (std::size_t i = 0; i < n; ++i) res.score[i] = dets[i].score;
  for (const auto& [c, r] : rows)
    for (std::size_t k = 0; k < r.size(); ++k) {
      const ctx::Rescored x = ctx::rescore(dets[r[k]].score, ratio[c][Eigen::Index(k)], f_geo[r[k]], f_cont[r[k]],
                                           model.calibration[std::size_t(model.index(c))], model.context_weight);
      res.score[r[k]] = x.score;
      res.ratio[r[k]] = x.ratio;
    }
  for (auto& [c, k] : res.configuration) k = rows.at(c)[k];
  return res;
}

}  // namespace nbp
