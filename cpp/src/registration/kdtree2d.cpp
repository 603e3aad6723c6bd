#include "holoscene/registration/kdtree2d.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "leaf_scan_neon.hpp"

namespace holoscene::registration {

KdTree2D::KdTree2D(const double* xy, std::size_t n, int leaf_size) { build(xy, n, leaf_size); }

KdTree2D::KdTree2D(const std::vector<Eigen::Vector2d>& points, int leaf_size) {
  std::vector<double> xy(2 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    xy[2 * i] = points[i].x();
    xy[2 * i + 1] = points[i].y();
  }
  build(xy.data(), points.size(), leaf_size);
}

void KdTree2D::build(const double* xy, std::size_t n, int leaf_size) {
  if (leaf_size < 1) throw std::invalid_argument("leaf_size must be >= 1, got " + std::to_string(leaf_size));
  if (n > 0xFFFFFFF0u) throw std::invalid_argument("too many points for KdTree2D: " + std::to_string(n));
  if (n > 0 && xy == nullptr) throw std::invalid_argument("points must not be null");
  for (std::size_t i = 0; i < 2 * n; ++i)
    if (!std::isfinite(xy[i]))
      throw std::invalid_argument("points must be finite, got a non-finite coordinate at row " + std::to_string(i / 2));
  original_.assign(xy, xy + 2 * n);
  index_.resize(n);
  std::iota(index_.begin(), index_.end(), 0u);
  nodes_.clear();
  nodes_.reserve(n / std::max(1, leaf_size) * 2 + 2);
  if (n > 0) build_node(0, static_cast<std::uint32_t>(n), leaf_size);
  sorted_.resize(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    sorted_[2 * i] = original_[2 * index_[i]];
    sorted_[2 * i + 1] = original_[2 * index_[i] + 1];
  }
}

std::int32_t KdTree2D::build_node(std::uint32_t begin, std::uint32_t end, int leaf_size) {
  const std::int32_t id = static_cast<std::int32_t>(nodes_.size());
  nodes_.push_back(Node{begin, end, -1, -1, 0, 0.0});
  if (end - begin <= static_cast<std::uint32_t>(leaf_size)) return id;
  double lo[2] = {original_[2 * index_[begin]], original_[2 * index_[begin] + 1]};
  double hi[2] = {lo[0], lo[1]};
  for (std::uint32_t i = begin; i < end; ++i) {
    for (int d = 0; d < 2; ++d) {
      const double v = original_[2 * index_[i] + d];
      lo[d] = std::min(lo[d], v);
      hi[d] = std::max(hi[d], v);
    }
  }
  const int dim = (hi[1] - lo[1] > hi[0] - lo[0]) ? 1 : 0;
  if (hi[dim] - lo[dim] <= 0.0) return id;  // all points identical: keep as a (large) leaf
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                   [&](std::uint32_t a, std::uint32_t b) { return original_[2 * a + dim] < original_[2 * b + dim]; });
  const double split = original_[2 * index_[mid] + dim];
  const std::int32_t left = build_node(begin, mid, leaf_size);
  const std::int32_t right = build_node(mid, end, leaf_size);
  Node& node = nodes_[id];
  node.left = left;
  node.right = right;
  node.dim = dim;
  node.split = split;
  return id;
}

namespace {

struct NearestState {
  double qx, qy;
  double best_d2;
  std::int64_t best;
};

}  // namespace

std::int64_t KdTree2D::nearest(const Eigen::Vector2d& q, double* out_distance_sq, double max_distance_sq) const {
  double best_d2 = max_distance_sq;
  std::int64_t best = -1;
  if (nodes_.empty()) {
    if (out_distance_sq) *out_distance_sq = std::numeric_limits<double>::infinity();
    return -1;
  }
  const double qx = q.x(), qy = q.y();
  // Explicit stack of (node, squared distance lower bound to the splitting plane). Median splits keep the
  // depth <= 32 for uint32 point counts, and at most one far sibling per level is pending, so 128 never fills.
  struct Item {
    std::int32_t node;
    double bound;
  };
  Item stack[128];
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const Item it = stack[--top];
    if (it.bound >= best_d2) continue;
    const Node* node = &nodes_[it.node];
    while (node->left >= 0) {
      const double diff = (node->dim == 0 ? qx : qy) - node->split;
      const std::int32_t near = diff < 0 ? node->left : node->right;
      const std::int32_t far = diff < 0 ? node->right : node->left;
      const double d2 = diff * diff;
      if (d2 < best_d2 && top < 128) stack[top++] = {far, d2};
      node = &nodes_[near];
    }
    const double* p = sorted_.data() + 2 * node->begin;
#if HOLOSCENE_NEON
    detail::scan_leaf_neon(p, node->begin, node->end, qx, qy, best_d2, best);
#else
    for (std::uint32_t i = node->begin; i < node->end; ++i, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      if (d2 < best_d2) {
        best_d2 = d2;
        best = i;
      }
    }
#endif
  }
  if (best < 0) {
    if (out_distance_sq) *out_distance_sq = std::numeric_limits<double>::infinity();
    return -1;
  }
  if (out_distance_sq) *out_distance_sq = best_d2;
  return index_[static_cast<std::size_t>(best)];
}

int KdTree2D::knn(const Eigen::Vector2d& q, int k, std::int64_t* out_index, double* out_distance_sq,
                  double max_distance_sq) const {
  if (k <= 0 || nodes_.empty()) return 0;
  const double qx = q.x(), qy = q.y();
  int count = 0;
  // The traversal repeats nearest()'s on purpose: one template shared by both (bounds and leaf scans as
  // lambdas) made nearest() ~10 % slower (icp2d 0.295 -> 0.326 ms per Malaga pair), as its best distance no
  // longer stayed in a register.
  // out arrays kept sorted ascending; the bound is the k-th distance once full.
  auto bound = [&]() { return count < k ? max_distance_sq : out_distance_sq[count - 1]; };
  struct Item {
    std::int32_t node;
    double bound;
  };
  Item stack[128];
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const Item it = stack[--top];
    if (it.bound >= bound()) continue;
    const Node* node = &nodes_[it.node];
    while (node->left >= 0) {
      const double diff = (node->dim == 0 ? qx : qy) - node->split;
      const std::int32_t near = diff < 0 ? node->left : node->right;
      const std::int32_t far = diff < 0 ? node->right : node->left;
      const double d2 = diff * diff;
      if (d2 < bound() && top < 128) stack[top++] = {far, d2};
      node = &nodes_[near];
    }
    const double* p = sorted_.data() + 2 * node->begin;
    for (std::uint32_t i = node->begin; i < node->end; ++i, p += 2) {
      const double dx = p[0] - qx, dy = p[1] - qy;
      const double d2 = dx * dx + dy * dy;
      if (d2 >= bound()) continue;
      int j = count < k ? count++ : k - 1;
      while (j > 0 && out_distance_sq[j - 1] > d2) {
        out_distance_sq[j] = out_distance_sq[j - 1];
        out_index[j] = out_index[j - 1];
        --j;
      }
      out_distance_sq[j] = d2;
      out_index[j] = i;  // tree order for now
    }
  }
  for (int j = 0; j < count; ++j) out_index[j] = index_[static_cast<std::size_t>(out_index[j])];
  return count;
}

}  // namespace holoscene::registration
