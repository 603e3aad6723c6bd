// The per-frame ADAS chain of an embedded C++ stack (docs/embedded.md), on a synthetic frame:
// stereo pair -> SGM disparity; laser scan -> ICP against the previous scan (ego-motion) -> rolling
// occupancy grid moved by the ego-motion and updated with the scan. Exits non-zero if a result is off.
#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/core.hpp>

#include "holoscene/core/threads.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/registration/icp2d.hpp"
#include "holoscene/stereo/sgm.hpp"

namespace hs = holoscene;

// A scan of a square room 8 m wide (walls at +-4 m) seen from (x, y): ranges of 181 beams over 180 degrees.
static std::vector<double> room_scan(double x, double y, const std::vector<double>& angles) {
  std::vector<double> r(angles.size());
  for (std::size_t i = 0; i < angles.size(); ++i) {
    const double c = std::cos(angles[i]), s = std::sin(angles[i]);
    const double tx = c > 0 ? (4 - x) / c : c < 0 ? (-4 - x) / c : 1e9;
    const double ty = s > 0 ? (4 - y) / s : s < 0 ? (-4 - y) / s : 1e9;
    r[i] = std::min(tx, ty);
  }
  return r;
}

int main() {
  hs::set_num_threads(2);  // SGM's two passes; everything below runs on the calling thread or these two

  // Built once: the matcher keeps its buffers across frames of one size (no allocation per frame after the first).
  hs::stereo::SGMParams sp;
  sp.max_disparity = 32;
  const hs::stereo::SGM sgm(sp);
  hs::grid::OccupancyGrid grid(0.1, 12.0, 12.0, Eigen::Vector2d(-6.0, -6.0));
  hs::registration::ICP2DConfig icp_config;
  std::vector<double> angles(181);
  for (int i = 0; i < 181; ++i) angles[i] = -M_PI / 2 + M_PI * i / 180.0;

  std::vector<double> prev_xy;
  cv::Mat left(120, 160, CV_8UC1), right(120, 160, CV_8UC1);
  cv::RNG rng(7);
  int failures = 0;
  for (int frame = 0; frame < 3; ++frame) {
    // stereo: a textured fronto-parallel plane at disparity 12
    rng.fill(left, cv::RNG::UNIFORM, 0, 256);
    right.setTo(0);
    left.colRange(12, 160).copyTo(right.colRange(0, 148));
    const cv::Mat disp = sgm.compute(left, right);
    const float d = disp.at<float>(60, 80);

    // laser: the vehicle drives 0.2 m per frame along x
    const std::vector<double> ranges = room_scan(0.2 * frame, 0.0, angles);
    std::vector<double> xy;
    for (std::size_t i = 0; i < ranges.size(); ++i)
      xy.insert(xy.end(), {ranges[i] * std::cos(angles[i]), ranges[i] * std::sin(angles[i])});
    Eigen::Matrix3d T_prev_cur = Eigen::Matrix3d::Identity();
    if (!prev_xy.empty()) {
      const hs::registration::ICP2DTarget target(prev_xy.data(), prev_xy.size() / 2);
      const auto res = hs::registration::icp2d(xy.data(), xy.size() / 2, target, T_prev_cur, icp_config);
      T_prev_cur = res.T_target_source;
      failures += !res.converged || std::abs(T_prev_cur(0, 2) - 0.2) > 0.02;
    }
    // rolling grid in the vehicle frame: move it by the inverse ego-motion, then insert the scan
    if (frame > 0) grid.move(T_prev_cur.inverse());
    const Eigen::Matrix3d T_vehicle_laser = Eigen::Matrix3d::Identity();
    grid.insert_scan(ranges.data(), angles.data(), ranges.size(), T_vehicle_laser, 30.0);
    std::printf("frame %d: disparity %.2f, ego dx %.3f m, grid updates %llu\n", frame, d, T_prev_cur(0, 2),
                static_cast<unsigned long long>(grid.update_count()));
    failures += !(std::abs(d - 12.f) < 0.5f);
    prev_xy = xy;
  }
  return failures == 0 ? 0 : 1;
}
