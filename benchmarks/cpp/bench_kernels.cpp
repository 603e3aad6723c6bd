// Times the hot kernels on one thread: `bench_kernels_<variant> [--reps N] [--only NAME]`.
// Prints one line per kernel: "<name> <median ns per call> <calls>". --reps 0 runs the setup only (for
// instruction counts: a run with --reps 1 minus one with --reps 0 = the instructions of one call);
// --small 1 shrinks every input 4x (16x fewer pixels) so that counting stays fast.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "holoscene/core/threads.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/registration/kdtree2d.hpp"
#include "stereo/sgm_kernels.hpp"

using namespace holoscene;

namespace {

struct Gen {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double unit() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
};

volatile std::uint64_t g_sink = 0;

void run(const std::string& name, const std::string& only, int reps, const std::function<std::uint64_t()>& call) {
  if (!only.empty() && only != name) return;
  std::vector<double> ns;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    g_sink = g_sink + call();
    ns.push_back(std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ns.begin(), ns.end());
  std::printf("%s %.0f %d\n", name.c_str(), ns.empty() ? 0.0 : ns[ns.size() / 2], reps);
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 5, small = 0;
  std::string only;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--reps")) reps = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--small")) small = std::atoi(argv[i + 1]);
  }
  set_num_threads(1);
  Gen g{2024};

  // stereo: 320 x 240, census 9 x 7, 64 disparities
  const int W = small ? 80 : 320, H = small ? 60 : 240, D = 64;
  std::vector<std::uint8_t> left(std::size_t(W) * H), right(left.size());
  for (std::size_t i = 0; i < left.size(); ++i) left[i] = std::uint8_t(g.next()), right[i] = std::uint8_t(g.next());
  std::vector<std::uint64_t> cl(left.size()), cr(left.size());
  stereo::detail::census_rows(left.data(), W, H, 9, 7, 0, H, cl.data());
  stereo::detail::census_rows(right.data(), W, H, 9, 7, 0, H, cr.data());
  std::vector<std::uint8_t> cost(std::size_t(W) * H * D);
  std::vector<std::uint64_t> rev(std::size_t(W) + D);
  for (int y = 0; y < H; ++y)
    stereo::detail::hamming_cost_row(cl.data() + y * W, cr.data() + y * W, W, 0, D, rev.data(), cost.data() + std::size_t(y) * W * D);
  const stereo::detail::Penalties pen = stereo::detail::make_penalties(7, 86, 10.f);

  const std::string px = std::to_string(W) + "x" + std::to_string(H);
  run("census_9x7_" + px, only, reps, [&] {
    stereo::detail::census_rows(left.data(), W, H, 9, 7, 0, H, cl.data());
    return cl[W * H / 2];
  });
  run("hamming_" + px + "_d64", only, reps, [&] {
    for (int y = 0; y < H; ++y)
      stereo::detail::hamming_cost_row(cl.data() + y * W, cr.data() + y * W, W, 0, D, rev.data(),
                                       cost.data() + std::size_t(y) * W * D);
    return std::uint64_t(cost[12345]);
  });
  run("sgm_aggregate8_" + px + "_d64", only, reps, [&] {
    const auto S = stereo::detail::aggregate(cost.data(), left.data(), W, H, D, pen, stereo::detail::kMask8, 64, false);
    return std::uint64_t(S[777]);
  });

  // grid: 361 beams up to 10 m into a 0.05 m grid of 40 x 40 m (traversal + update)
  grid::OccupancyGrid og(0.05, 40.0, 40.0, Eigen::Vector2d(-20.0, -20.0));
  const int beams = small ? 91 : 361;
  std::vector<double> angles(beams), ranges(beams);
  for (int i = 0; i < beams; ++i) angles[i] = -M_PI / 2 + M_PI * i / (beams - 1), ranges[i] = 2.0 + 8.0 * g.unit();
  const Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  run("grid_insert_scan_" + std::to_string(beams), only, reps, [&] {
    og.insert_scan(ranges.data(), angles.data(), ranges.size(), T, 30.0);
    return og.update_count();
  });

  // ICP nearest neighbours: 2000 target points on walls, 2000 queries near them
  std::vector<double> xy(4000);
  for (int i = 0; i < 2000; ++i) {
    const double t = 20.0 * g.unit();
    xy[2 * i] = i % 2 ? t : 0.05 * g.unit();
    xy[2 * i + 1] = i % 2 ? 0.05 * g.unit() : t;
  }
  const registration::KdTree2D tree(xy.data(), 2000);
  std::vector<Eigen::Vector2d> queries(small ? 500 : 2000);
  for (auto& q : queries) {
    q.x() = 20.0 * g.unit();  // two statements: argument evaluation order differs by ABI
    q.y() = 0.3 * g.unit();
  }
  run("kdtree_nearest_" + std::to_string(queries.size()), only, reps, [&] {
    std::uint64_t s = 0;
    double d2;
    for (const auto& q : queries) s += std::uint64_t(tree.nearest(q, &d2));
    return s;
  });
  return 0;
}
