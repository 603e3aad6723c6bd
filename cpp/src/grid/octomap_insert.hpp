#pragma once
// Internal: OcTree::insertPointCloud's update, faster. OctoMap casts every ray into a hash set of keys
// (std::unordered_set, under a lock when it runs threads) and then updates each voxel non-lazily (inner nodes
// and pruning at every update). Here the rays are cast with the tree's own computeRayKeys into a bitmap over
// the key box of the cloud (threads: holoscene's, atomic word ORs), and every marked voxel gets the same single
// update (hits over misses) lazily; the caller settles inner nodes and pruning once, before the tree is read.
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "../core/parallel.hpp"

namespace holoscene::grid {

namespace detail_octomap {

struct KeyBox {  // keys lo[i] .. lo[i] + n[i] - 1 on each axis
  std::array<int, 3> lo{}, n{};
  std::size_t cells() const { return std::size_t(n[0]) * n[1] * n[2]; }
  bool index(const octomap::OcTreeKey& k, std::size_t& out) const {
    std::size_t idx = 0;
    for (int i = 2; i >= 0; --i) {
      const int d = int(k[i]) - lo[i];
      if (d < 0 || d >= n[i]) return false;
      idx = idx * std::size_t(n[i]) + std::size_t(d);
    }
    out = idx;
    return true;
  }
  octomap::OcTreeKey key(std::size_t idx) const {
    octomap::OcTreeKey k;
    for (int i = 0; i < 3; ++i) {
      k[i] = octomap::key_type(lo[i] + int(idx % std::size_t(n[i])));
      idx /= std::size_t(n[i]);
    }
    return k;
  }
};

inline uint64_t pack(const octomap::OcTreeKey& k) {
  return (uint64_t(k[2]) << 32) | (uint64_t(k[1]) << 16) | uint64_t(k[0]);
}

}  // namespace detail_octomap

/// The update of tree.insertPointCloud(cloud, origin, max_range) (no bounding box limit set on the tree), done
/// lazily. Returns false, changing nothing, when the rays' key box exceeds max_cells (caller falls back).
inline bool insert_cloud_lazily(octomap::OcTree& tree, const octomap::Pointcloud& cloud, const octomap::point3d& origin,
                                double max_range, std::size_t max_cells = std::size_t(1) << 27) {
  using octomap::OcTreeKey;
  using octomap::point3d;
  const int n = int(cloud.size());
  OcTreeKey key_origin;
  if (n == 0 || !tree.coordToKeyChecked(origin, key_origin)) return n == 0;
  // ray ends as computeUpdate makes them (float arithmetic of octomath), and the key box around them
  std::vector<point3d> ends(cloud.size());
  std::vector<uint8_t> hit(cloud.size());
  detail_octomap::KeyBox box;
  std::array<int, 3> lo{key_origin[0], key_origin[1], key_origin[2]}, hi = lo;
  for (int i = 0; i < n; ++i) {
    const point3d& p = cloud[i];
    hit[i] = (max_range < 0.0) || ((p - origin).norm() <= max_range);
    ends[i] = hit[i] ? p : origin + (p - origin).normalized() * float(max_range);
    OcTreeKey k;
    if (!tree.coordToKeyChecked(ends[i], k)) continue;  // computeRayKeys refuses the ray (and the end point)
    for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], int(k[a])), hi[a] = std::max(hi[a], int(k[a]));
  }
  for (int a = 0; a < 3; ++a) {  // a margin: a DDA step may round past the end key
    box.lo[a] = std::max(lo[a] - 2, 0);
    box.n[a] = std::min(hi[a] + 2, 65535) - box.lo[a] + 1;
  }
  if (box.cells() > max_cells) return false;

  const std::size_t words = (box.cells() + 63) / 64;
  std::vector<uint64_t> free_bits(words, 0);
  // threads only for large clouds: a 640x480 frame at every 8th pixel (~4800 rays) casts in ~1 ms, less than
  // a thread team costs on a loaded machine
  const int threads = std::max(1, std::min(get_num_threads(), n / 16384));
  const auto parts = static_cast<std::size_t>(threads);
  std::vector<std::vector<uint64_t>> occupied(parts), outside(parts);
  holoscene::detail::parallel_for(0, threads, [&](int t) {
    octomap::KeyRay ray;
    const bool shared = threads > 1;
    for (int i = int(int64_t(n) * t / threads), e = int(int64_t(n) * (t + 1) / threads); i < e; ++i) {
      if (tree.computeRayKeys(origin, ends[i], ray)) {
        for (const OcTreeKey& k : ray) {
          std::size_t idx;
          if (!box.index(k, idx)) {
            outside[t].push_back(detail_octomap::pack(k));
            continue;
          }
          const uint64_t bit = uint64_t(1) << (idx & 63);
          uint64_t& w = free_bits[idx >> 6];
          if (!shared) w |= bit;
          else if (!(__atomic_load_n(&w, __ATOMIC_RELAXED) & bit)) __atomic_fetch_or(&w, bit, __ATOMIC_RELAXED);
        }
      }
      OcTreeKey k;
      if (hit[i] && tree.coordToKeyChecked(ends[i], k)) occupied[t].push_back(detail_octomap::pack(k));
    }
  });
  auto merged = [](std::vector<std::vector<uint64_t>>& parts) {
    std::vector<uint64_t> all;
    for (auto& p : parts) all.insert(all.end(), p.begin(), p.end());
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    return all;
  };
  const std::vector<uint64_t> occ = merged(occupied), out = merged(outside);
  auto unpack = [](uint64_t p) {
    return OcTreeKey(octomap::key_type(p & 0xffff), octomap::key_type((p >> 16) & 0xffff), octomap::key_type(p >> 32));
  };
  for (uint64_t p : occ) {  // hits over misses
    std::size_t idx;
    if (box.index(unpack(p), idx)) free_bits[idx >> 6] &= ~(uint64_t(1) << (idx & 63));
  }
  for (std::size_t w = 0; w < words; ++w)
    for (uint64_t bits = free_bits[w]; bits; bits &= bits - 1)
      tree.updateNode(box.key(w * 64 + std::size_t(__builtin_ctzll(bits))), false, true);
  for (uint64_t p : out)
    if (!std::binary_search(occ.begin(), occ.end(), p)) tree.updateNode(unpack(p), false, true);
  for (uint64_t p : occ) tree.updateNode(unpack(p), true, true);
  return true;
}

}  // namespace holoscene::grid
