// Ray-cast scene (public API in holoscene/sim/raycast.hpp). One concept, the Scene class (primitives, their
// BVH, ray/primitive intersection, ray and camera casting), hence one file of about 600 lines.
#include "holoscene/sim/raycast.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "../core/format.hpp"
#include "../core/parallel.hpp"

namespace holoscene::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLeafSize = 4;

using holoscene::detail::format_number;

void require_finite_positive(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0)
    throw std::invalid_argument(std::string(name) + " must be finite and > 0, got " + format_number(v));
}

// Arguments of cast_rays / cast_occlusion: n >= 0, max_range > 0, finite origins, finite non-zero directions.
void require_rays(const double* origins, const double* directions, int n, double max_range) {
  if (n < 0) throw std::invalid_argument("n must be >= 0, got " + std::to_string(n));
  if (!(max_range > 0.0)) throw std::invalid_argument("max_range must be > 0, got " + format_number(max_range));
  for (int i = 0; i < n; ++i) {
    const Eigen::Map<const Eigen::Vector3d> o(origins + 3 * i), d(directions + 3 * i);
    if (!o.allFinite()) throw std::invalid_argument("origins row " + std::to_string(i) + " is not finite");
    const double len = d.norm();
    if (!std::isfinite(len) || len < 1e-12)
      throw std::invalid_argument("directions row " + std::to_string(i) + " must be finite and non-zero, got norm " +
                                  format_number(len));
  }
}

// body(i, origin, unit direction) for every ray of cast_rays / cast_occlusion, in parallel (chunks of 64 rays;
// fewer than 4096 rays run on the calling thread).
template <class Body>
void for_each_ray(const double* origins, const double* directions, int n, Body&& body) {
  detail::parallel_for(
      0, n,
      [&](int i) {
        const Eigen::Vector3d o = Eigen::Map<const Eigen::Vector3d>(origins + 3 * i);
        const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(directions + 3 * i).normalized();
        body(i, o, d);
      },
      64, /*serial_below=*/4096);
}

void require_rigid(const Eigen::Matrix4d& T, const char* name) {
  if (!T.allFinite()) throw std::invalid_argument(std::string(name) + " must be finite, got NaN/inf entries");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > 1e-6 || R.determinant() < 0.0)
    throw std::invalid_argument(std::string(name) +
                                " must be a rigid transform (orthonormal rotation, det +1), got R^T R - I max error " +
                                format_number(err) + " and det " + format_number(R.determinant()));
  const Eigen::RowVector4d last = T.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
    throw std::invalid_argument(std::string(name) + " must have last row (0, 0, 0, 1)");
}

inline void slab_box(const Eigen::Vector3d& o, const Eigen::Vector3d& inv_d, const float* lo, const float* hi,
                     double t_min, double t_max, double& t_enter, bool& hit) {
  double t0 = t_min, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    double ta = (static_cast<double>(lo[a]) - o[a]) * inv_d[a];
    double tb = (static_cast<double>(hi[a]) - o[a]) * inv_d[a];
    if (ta > tb) std::swap(ta, tb);
    // NaN (0 * inf) when the origin lies on a slab and the ray is parallel: treat as inside.
    if (ta == ta) t0 = std::max(t0, ta);
    if (tb == tb) t1 = std::min(t1, tb);
    if (t0 > t1) {
      hit = false;
      return;
    }
  }
  t_enter = t0;
  hit = true;
}

}  // namespace

int Scene::push(Primitive p) {
  Cached c;
  const Eigen::Matrix3d R = p.T_world_prim.topLeftCorner<3, 3>();
  c.R_prim_world = R.transpose();
  c.t_prim_world = -(R.transpose() * p.T_world_prim.topRightCorner<3, 1>());
  prims_.push_back(p);
  if (p.type != PrimitiveType::Plane) {
    // The BVH keeps float bounds: a quad at x = 1e308 had infinite bounds and crashed build(). Every
    // primitive must lie within kMaxCoordinate of the origin (sizes and positions were each finite).
    constexpr double kMaxCoordinate = 1e12;
    Eigen::Vector3d lo, hi;
    bounds(static_cast<int>(prims_.size()) - 1, lo, hi);
    if (!(lo.cwiseAbs().maxCoeff() <= kMaxCoordinate && hi.cwiseAbs().maxCoeff() <= kMaxCoordinate)) {
      prims_.pop_back();
      throw std::invalid_argument("primitive must lie within 1e12 m of the origin, got bounds (" +
                                  format_number(lo.x()) + ", " + format_number(lo.y()) + ", " + format_number(lo.z()) +
                                  ") .. (" + format_number(hi.x()) + ", " + format_number(hi.y()) + ", " +
                                  format_number(hi.z()) + ")");
    }
  }
  cache_.push_back(c);
  if (p.type == PrimitiveType::Plane) planes_.push_back(static_cast<int>(prims_.size()) - 1);
  built_ = false;
  return static_cast<int>(prims_.size()) - 1;
}

int Scene::add_box(const Eigen::Matrix4d& T_world_box, const Eigen::Vector3d& size, int material) {
  require_rigid(T_world_box, "T_world_box");
  for (int a = 0; a < 3; ++a) require_finite_positive(size[a], "size");
  return push({PrimitiveType::Box, T_world_box, size, material});
}

int Scene::add_cylinder(const Eigen::Matrix4d& T_world_prim, double radius, double height, int material) {
  require_rigid(T_world_prim, "T_world_prim");
  require_finite_positive(radius, "radius");
  require_finite_positive(height, "height");
  return push({PrimitiveType::Cylinder, T_world_prim, Eigen::Vector3d(radius, height, 0.0), material});
}

int Scene::add_sphere(const Eigen::Vector3d& center, double radius, int material) {
  if (!center.allFinite()) throw std::invalid_argument("center must be finite, got NaN/inf entries");
  require_finite_positive(radius, "radius");
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topRightCorner<3, 1>() = center;
  return push({PrimitiveType::Sphere, T, Eigen::Vector3d(radius, 0.0, 0.0), material});
}

int Scene::add_plane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal, int material) {
  if (!point.allFinite()) throw std::invalid_argument("point must be finite, got NaN/inf entries");
  if (point.cwiseAbs().maxCoeff() > 1e12) throw std::invalid_argument("point must lie within 1e12 m of the origin");
  const double len = normal.norm();
  if (!std::isfinite(len) || len < 1e-12)
    throw std::invalid_argument("normal must be a finite non-zero vector, got norm " + format_number(len));
  const Eigen::Vector3d n = normal / len;
  Eigen::Vector3d a = std::abs(n.x()) > 0.9 ? Eigen::Vector3d(0, 1, 0) : Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d u = (a - n * n.dot(a)).normalized();
  const Eigen::Vector3d v = n.cross(u);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 1>(0, 0) = u;
  T.block<3, 1>(0, 1) = v;
  T.block<3, 1>(0, 2) = n;
  T.topRightCorner<3, 1>() = point;
  return push({PrimitiveType::Plane, T, Eigen::Vector3d::Zero(), material});
}

int Scene::add_quad(const Eigen::Matrix4d& T_world_quad, double width, double height, int material) {
  require_rigid(T_world_quad, "T_world_quad");
  require_finite_positive(width, "width");
  require_finite_positive(height, "height");
  return push({PrimitiveType::Quad, T_world_quad, Eigen::Vector3d(width, height, 0.0), material});
}

const Primitive& Scene::primitive(int id) const {
  if (id < 0 || id >= size())
    throw std::invalid_argument("prim_id must be in [0, " + std::to_string(size()) + "), got " + std::to_string(id));
  return prims_[id];
}

void Scene::bounds(int id, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  const Primitive& p = primitive(id);
  const Eigen::Matrix3d R = p.T_world_prim.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = p.T_world_prim.topRightCorner<3, 1>();
  Eigen::Vector3d half, centre_local = Eigen::Vector3d::Zero();
  switch (p.type) {
    case PrimitiveType::Box:
      half = p.params / 2.0;
      break;
    case PrimitiveType::Cylinder:
      half = Eigen::Vector3d(p.params[0], p.params[0], p.params[1] / 2.0);
      centre_local = Eigen::Vector3d(0, 0, p.params[1] / 2.0);
      break;
    case PrimitiveType::Sphere:
      half = Eigen::Vector3d::Constant(p.params[0]);
      break;
    case PrimitiveType::Quad:
      half = Eigen::Vector3d(p.params[0] / 2.0, p.params[1] / 2.0, 0.0);
      break;
    case PrimitiveType::Plane:
    default:
      lo = Eigen::Vector3d::Constant(-kInf);
      hi = Eigen::Vector3d::Constant(kInf);
      return;
  }
  const Eigen::Vector3d c = R * centre_local + t;
  const Eigen::Vector3d ext = R.cwiseAbs() * half;
  lo = c - ext;
  hi = c + ext;
}

void Scene::build() {
  items_.clear();
  nodes_.clear();
  std::vector<Eigen::Vector3d> centroids(prims_.size()), los(prims_.size()), his(prims_.size());
  for (int i = 0; i < size(); ++i) {
    if (prims_[i].type == PrimitiveType::Plane) continue;
    bounds(i, los[i], his[i]);
    // Pad thin primitives (quads) so float bounds never cull a grazing hit.
    const Eigen::Vector3d pad = (his[i] - los[i]).cwiseAbs() * 1e-6 + Eigen::Vector3d::Constant(1e-6);
    los[i] -= pad;
    his[i] += pad;
    centroids[i] = (los[i] + his[i]) / 2.0;
    items_.push_back(i);
  }
  if (!items_.empty()) {
    nodes_.reserve(2 * items_.size());
    nodes_.push_back(Node{});
    build_recursive(0, 0, static_cast<int>(items_.size()), centroids, los, his);
  }
  built_ = true;
}

void Scene::build_recursive(int node, int begin, int end, std::vector<Eigen::Vector3d>& centroids,
                            std::vector<Eigen::Vector3d>& los, std::vector<Eigen::Vector3d>& his) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  Eigen::Vector3d clo = lo, chi = hi;
  for (int i = begin; i < end; ++i) {
    const int id = items_[i];
    lo = lo.cwiseMin(los[id]);
    hi = hi.cwiseMax(his[id]);
    clo = clo.cwiseMin(centroids[id]);
    chi = chi.cwiseMax(centroids[id]);
  }
  // Round outward so float bounds contain the double ones.
  for (int a = 0; a < 3; ++a) {
    nodes_[node].lo[a] = std::nextafter(static_cast<float>(lo[a]), -std::numeric_limits<float>::infinity());
    nodes_[node].hi[a] = std::nextafter(static_cast<float>(hi[a]), std::numeric_limits<float>::infinity());
  }
  const int n = end - begin;
  const Eigen::Vector3d ext = chi - clo;
  if (n <= 2 || ext.maxCoeff() <= 0.0) {
    nodes_[node].left_or_first = begin;
    nodes_[node].count = n;
    return;
  }
  // Binned surface-area heuristic over the three axes.
  constexpr int kBins = 16;
  auto area = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const Eigen::Vector3d e = (b - a).cwiseMax(0.0);
    return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
  };
  double best_cost = std::numeric_limits<double>::infinity();
  int best_axis = -1, best_split = -1;
  for (int axis = 0; axis < 3; ++axis) {
    if (ext[axis] <= 0.0) continue;
    Eigen::Vector3d blo[kBins], bhi[kBins];
    int bcount[kBins] = {0};
    for (int b = 0; b < kBins; ++b) {
      blo[b] = Eigen::Vector3d::Constant(kInf);
      bhi[b] = Eigen::Vector3d::Constant(-kInf);
    }
    const double scale = kBins / ext[axis];
    for (int i = begin; i < end; ++i) {
      const int id = items_[i];
      const int b = std::min(kBins - 1, static_cast<int>((centroids[id][axis] - clo[axis]) * scale));
      ++bcount[b];
      blo[b] = blo[b].cwiseMin(los[id]);
      bhi[b] = bhi[b].cwiseMax(his[id]);
    }
    double right_area[kBins];
    int right_count[kBins];
    Eigen::Vector3d rlo = Eigen::Vector3d::Constant(kInf), rhi = Eigen::Vector3d::Constant(-kInf);
    int rc = 0;
    for (int b = kBins - 1; b > 0; --b) {
      rlo = rlo.cwiseMin(blo[b]);
      rhi = rhi.cwiseMax(bhi[b]);
      rc += bcount[b];
      right_area[b] = rc ? area(rlo, rhi) : 0.0;
      right_count[b] = rc;
    }
    Eigen::Vector3d llo = Eigen::Vector3d::Constant(kInf), lhi = Eigen::Vector3d::Constant(-kInf);
    int lc = 0;
    for (int b = 0; b < kBins - 1; ++b) {
      llo = llo.cwiseMin(blo[b]);
      lhi = lhi.cwiseMax(bhi[b]);
      lc += bcount[b];
      if (lc == 0 || right_count[b + 1] == 0) continue;
      const double cost = lc * area(llo, lhi) + right_count[b + 1] * right_area[b + 1];
      if (cost < best_cost) {
        best_cost = cost;
        best_axis = axis;
        best_split = b + 1;
      }
    }
  }
  const double leaf_cost = n * area(lo, hi);
  int mid;
  if (best_axis < 0) {
    if (n <= kLeafSize) {
      nodes_[node].left_or_first = begin;
      nodes_[node].count = n;
      return;
    }
    int axis = 0;
    if (ext[1] > ext[axis]) axis = 1;
    if (ext[2] > ext[axis]) axis = 2;
    mid = begin + n / 2;
    std::nth_element(items_.begin() + begin, items_.begin() + mid, items_.begin() + end,
                     [&](int a, int b) { return centroids[a][axis] < centroids[b][axis]; });
  } else {
    // Traversal cost ~1 box test per child vs one primitive test per item: stop when splitting does not pay.
    if (n <= kLeafSize && best_cost + 0.5 * area(lo, hi) >= leaf_cost) {
      nodes_[node].left_or_first = begin;
      nodes_[node].count = n;
      return;
    }
    const double scale = kBins / ext[best_axis];
    auto it = std::partition(items_.begin() + begin, items_.begin() + end, [&](int id) {
      const int b = std::min(kBins - 1, static_cast<int>((centroids[id][best_axis] - clo[best_axis]) * scale));
      return b < best_split;
    });
    mid = static_cast<int>(it - items_.begin());
    if (mid == begin || mid == end) mid = begin + n / 2;
  }
  const int left = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{});
  nodes_.push_back(Node{});
  nodes_[node].left_or_first = left;
  nodes_[node].count = 0;
  build_recursive(left, begin, mid, centroids, los, his);
  build_recursive(left + 1, mid, end, centroids, los, his);
}

bool Scene::intersect_prim(int id, const Eigen::Vector3d& ow, const Eigen::Vector3d& dw, double t_min,
                           double t_max, double& t, Eigen::Vector3d& n_local, Eigen::Vector3d& local) const {
  const Primitive& p = prims_[id];
  const Cached& c = cache_[id];
  const Eigen::Vector3d o = c.R_prim_world * ow + c.t_prim_world;
  const Eigen::Vector3d d = c.R_prim_world * dw;
  switch (p.type) {
    case PrimitiveType::Box: {
      const Eigen::Vector3d half = p.params / 2.0;
      double t0 = -kInf, t1 = kInf;
      int a0 = -1, a1 = -1;
      for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
          if (o[a] < -half[a] || o[a] > half[a]) return false;
          continue;
        }
        double ta = (-half[a] - o[a]) / d[a];
        double tb = (half[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        if (ta > t0) { t0 = ta; a0 = a; }
        if (tb < t1) { t1 = tb; a1 = a; }
      }
      if (t0 > t1) return false;
      int axis;
      if (t0 > t_min && t0 <= t_max) {
        t = t0;
        axis = a0;
      } else if (t1 > t_min && t1 <= t_max) {  // origin inside the box
        t = t1;
        axis = a1;
      } else {
        return false;
      }
      if (axis < 0) return false;
      local = o + t * d;
      n_local = Eigen::Vector3d::Zero();
      n_local[axis] = local[axis] > 0 ? 1.0 : -1.0;
      return true;
    }
    case PrimitiveType::Cylinder: {
      const double r = p.params[0], h = p.params[1];
      double best = kInf;
      Eigen::Vector3d bn = Eigen::Vector3d::Zero();
      // Side: (ox + t dx)^2 + (oy + t dy)^2 = r^2.
      const double A = d.x() * d.x() + d.y() * d.y();
      if (A > 0.0) {
        const double B = o.x() * d.x() + o.y() * d.y();
        const double C = o.x() * o.x() + o.y() * o.y() - r * r;
        const double disc = B * B - A * C;
        if (disc >= 0.0) {
          const double sq = std::sqrt(disc);
          const double roots[2] = {(-B - sq) / A, (-B + sq) / A};
          for (double tr : roots) {
            if (tr <= t_min || tr > t_max || tr >= best) continue;
            const double z = o.z() + tr * d.z();
            if (z < 0.0 || z > h) continue;
            best = tr;
            const Eigen::Vector3d q = o + tr * d;
            bn = Eigen::Vector3d(q.x(), q.y(), 0.0) / r;
          }
        }
      }
      // Caps.
      if (d.z() != 0.0) {
        for (int k = 0; k < 2; ++k) {
          const double zc = k == 0 ? 0.0 : h;
          const double tc = (zc - o.z()) / d.z();
          if (tc <= t_min || tc > t_max || tc >= best) continue;
          const double x = o.x() + tc * d.x(), y = o.y() + tc * d.y();
          if (x * x + y * y > r * r) continue;
          best = tc;
          bn = Eigen::Vector3d(0, 0, k == 0 ? -1.0 : 1.0);
        }
      }
      if (!std::isfinite(best)) return false;
      t = best;
      n_local = bn;
      local = o + t * d;
      return true;
    }
    case PrimitiveType::Sphere: {
      const double r = p.params[0];
      const double A = d.squaredNorm();
      const double B = o.dot(d);
      const double C = o.squaredNorm() - r * r;
      const double disc = B * B - A * C;
      if (disc < 0.0) return false;
      const double sq = std::sqrt(disc);
      double tr = (-B - sq) / A;
      if (tr <= t_min || tr > t_max) {
        tr = (-B + sq) / A;
        if (tr <= t_min || tr > t_max) return false;
      }
      t = tr;
      local = o + t * d;
      n_local = local / r;
      return true;
    }
    case PrimitiveType::Plane:
    case PrimitiveType::Quad: {
      if (d.z() == 0.0) return false;
      const double tp = -o.z() / d.z();
      if (tp <= t_min || tp > t_max) return false;
      local = o + tp * d;
      local.z() = 0.0;
      if (p.type == PrimitiveType::Quad &&
          (std::abs(local.x()) > p.params[0] / 2.0 || std::abs(local.y()) > p.params[1] / 2.0))
        return false;
      t = tp;
      n_local = Eigen::Vector3d(0, 0, 1);
      return true;
    }
  }
  return false;
}

template <bool AnyHit>
bool Scene::traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min, double t_max,
                     RayHit& hit) const {
  if (!built_) throw std::invalid_argument("scene: call build() before intersect() after adding primitives");
  double best = t_max;
  int best_id = -1;
  Eigen::Vector3d best_n = Eigen::Vector3d::Zero(), best_local = Eigen::Vector3d::Zero();
  double t;
  Eigen::Vector3d n, local;
  for (int id : planes_) {
    if (intersect_prim(id, origin, direction, t_min, best, t, n, local) && t <= best) {
      best = t;
      best_id = id;
      best_n = n;
      best_local = local;
      if (AnyHit) break;
    }
  }
  if (!nodes_.empty() && !(AnyHit && best_id >= 0)) {
    Eigen::Vector3d inv_d;
    for (int a = 0; a < 3; ++a) inv_d[a] = 1.0 / direction[a];
    int stack[64];
    int sp = 0;
    double t_enter;
    bool box_hit;
    slab_box(origin, inv_d, nodes_[0].lo, nodes_[0].hi, t_min, best, t_enter, box_hit);
    if (box_hit) stack[sp++] = 0;
    while (sp > 0) {
      const Node& node = nodes_[stack[--sp]];
      if (node.count > 0) {
        for (int i = node.left_or_first; i < node.left_or_first + node.count; ++i) {
          const int id = items_[i];
          if (intersect_prim(id, origin, direction, t_min, best, t, n, local) && t <= best) {
            best = t;
            best_id = id;
            best_n = n;
            best_local = local;
            if (AnyHit) {
              sp = 0;
              break;
            }
          }
        }
        continue;
      }
      const int l = node.left_or_first, r = l + 1;
      double tl, tr;
      bool hl, hr;
      slab_box(origin, inv_d, nodes_[l].lo, nodes_[l].hi, t_min, best, tl, hl);
      slab_box(origin, inv_d, nodes_[r].lo, nodes_[r].hi, t_min, best, tr, hr);
      // Push the farther child first so the nearer one is visited first.
      if (hl && hr) {
        if (tl <= tr) {
          stack[sp++] = r;
          stack[sp++] = l;
        } else {
          stack[sp++] = l;
          stack[sp++] = r;
        }
      } else if (hl) {
        stack[sp++] = l;
      } else if (hr) {
        stack[sp++] = r;
      }
    }
  }
  if (best_id < 0) {
    hit.prim_id = -1;
    return false;
  }
  hit.t = best;
  hit.prim_id = best_id;
  hit.local = best_local;
  Eigen::Vector3d nw = prims_[best_id].T_world_prim.topLeftCorner<3, 3>() * best_n;
  if (nw.dot(direction) > 0.0) nw = -nw;
  hit.normal_world = nw;
  return true;
}

bool Scene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min, double t_max,
                      RayHit& hit) const {
  return traverse<false>(origin, direction, t_min, t_max, hit);
}

bool Scene::occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min,
                     double t_max) const {
  RayHit hit;
  return traverse<true>(origin, direction, t_min, t_max, hit);
}

CameraHits Scene::cast_camera(const Eigen::Matrix3d& K, const Eigen::Matrix4d& T_world_cam, int width, int height) {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("width and height must be > 0, got " + std::to_string(width) + " and " +
                                std::to_string(height));
  if (static_cast<long long>(width) * height > (1LL << 28))
    throw std::invalid_argument("width * height is too large (" + std::to_string(width) + " x " +
                                std::to_string(height) + ")");
  if (!K.allFinite() || K(0, 0) <= 0.0 || K(1, 1) <= 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0)
    throw std::invalid_argument("K must be a finite upper-triangular intrinsic matrix with fx, fy > 0 and K[2] = (0, 0, 1)");
  require_rigid(T_world_cam, "T_world_cam");
  if (!built_) build();

  CameraHits out;
  out.width = width;
  out.height = height;
  const size_t np = static_cast<size_t>(width) * height;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const float finf = std::numeric_limits<float>::infinity();
  out.depth.assign(np, finf);
  out.distance.assign(np, finf);
  out.prim_id.assign(np, -1);
  out.material.assign(np, -1);
  out.point.assign(np * 3, nan);
  out.normal.assign(np * 3, 0.0f);
  out.local.assign(np * 3, nan);

  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d R = T_world_cam.topLeftCorner<3, 3>();
  const Eigen::Vector3d c = T_world_cam.topRightCorner<3, 1>();
  detail::parallel_for(0, height, [&](int v) {
    RayHit hit;
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3d d_cam = Kinv * Eigen::Vector3d(u, v, 1.0);  // z = 1: t is the depth
      const double len = d_cam.norm();
      const Eigen::Vector3d d_world = R * (d_cam / len);
      if (!intersect(c, d_world, 0.0, kInf, hit)) continue;
      const size_t i = static_cast<size_t>(v) * width + u;
      out.distance[i] = static_cast<float>(hit.t);
      out.depth[i] = static_cast<float>(hit.t / len);
      out.prim_id[i] = hit.prim_id;
      out.material[i] = prims_[hit.prim_id].material;
      const Eigen::Vector3d pw = c + hit.t * d_world;
      for (int a = 0; a < 3; ++a) {
        out.point[3 * i + a] = pw[a];
        out.normal[3 * i + a] = static_cast<float>(hit.normal_world[a]);
        out.local[3 * i + a] = hit.local[a];
      }
    }
  });
  return out;
}

void Scene::cast_rays(const double* origins, const double* directions, int n, double max_range, double* distance,
                      int32_t* prim_id) {
  require_rays(origins, directions, n, max_range);
  if (!built_) build();
  for_each_ray(origins, directions, n, [&](int i, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    RayHit hit;
    if (intersect(o, d, 0.0, max_range, hit)) {
      distance[i] = hit.t;
      prim_id[i] = hit.prim_id;
    } else {
      distance[i] = kInf;
      prim_id[i] = -1;
    }
  });
}

void Scene::cast_occlusion(const double* origins, const double* directions, int n, double max_range,
                           uint8_t* occluded_out) {
  require_rays(origins, directions, n, max_range);
  if (!built_) build();
  for_each_ray(origins, directions, n, [&](int i, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    occluded_out[i] = occluded(o, d, 0.0, max_range) ? 1 : 0;
  });
}

}  // namespace holoscene::sim
