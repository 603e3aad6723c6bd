// The stereo inverse sensor model's per-pixel pass (public API in holoscene/grid/stereo_grid.hpp). Every
// expression keeps the operand order of the numpy reference so that the masses agree to the last bits (exp
// may differ from numpy's by an ulp).
#include "holoscene/grid/stereo_grid.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace holoscene::grid {

namespace {

struct Group {  // one (cell, depth) measurement: the obstacle pixels that fall in one cell
  double sx = 0, sy = 0, sz = 0;
  int64_t n = 0;
};

int64_t cell_index(double v, double o, double res) { return int64_t(std::floor((v - o) / res)); }

}  // namespace

void stereo_grid_masses(const float* disp, const uint8_t* labels, int height, int width, const StereoGridParams& p,
                        const GridGeometry& g, double* occ_w, uint8_t* road) {
  const std::size_t cells = std::size_t(g.width) * g.height;
  std::fill(occ_w, occ_w + cells, 0.0);
  std::fill(road, road + cells, uint8_t(0));
  const double res = g.resolution, fb = p.focal * p.baseline;
  const double s = std::sin(p.pitch), c = std::cos(p.pitch);
  auto inside = [&](int64_t ix, int64_t iy) { return ix >= 0 && ix < g.width && iy >= 0 && iy < g.height; };

  // Back-projection (points_from_disparity), road cells, and the obstacle groups in first-seen order (each
  // group sums its pixels in image order, as numpy's bincount does).
  std::unordered_map<uint64_t, std::size_t> index;
  std::vector<Group> groups;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t i = std::size_t(v) * width + u;
      const float df = disp[i];
      // float32 against the threshold rounded to float32, as numpy compares a float32 map with a Python float
      if (!std::isfinite(df) || !(df >= float(p.min_disparity))) continue;
      const uint8_t lab = labels[i];
      if (lab != 1 && lab != 2) continue;
      const double dv = double(df);
      const double Z = fb / dv;
      if (!(Z <= p.max_range)) continue;
      const double X = (double(u) - p.cx) * Z / p.focal;
      const double Y = (double(v) - p.cy) * Z / p.focal;
      const double px = p.x_offset + Z * c - Y * s, py = -X, pz = p.height - Y * c - Z * s;
      const int64_t ix = cell_index(px, g.ox, res), iy = cell_index(py, g.oy, res);
      if (lab == 1) {
        if (inside(ix, iy)) road[std::size_t(iy) * g.width + std::size_t(ix)] = 1;
        continue;
      }
      if (!(pz <= p.max_obstacle_height)) continue;
      // cells far outside the grid still form groups (their spread may reach into it): key on 32-bit pairs
      const uint64_t key = (uint64_t(ix) << 32) ^ uint64_t(uint32_t(iy));
      auto [it, fresh] = index.try_emplace(key, groups.size());
      if (fresh) groups.emplace_back();
      Group& gr = groups[it->second];
      gr.sx += px;
      gr.sy += py;
      gr.sz += Z;
      ++gr.n;
    }
  }

  // Gaussian spread of each measurement along its ray: samples every half cell within n_sigma sigma.
  const double cam_x = p.x_offset, cam_y = 0.0, step = 0.5 * res;
  for (const Group& gr : groups) {
    const double cnt = double(gr.n);
    const double gx = gr.sx / cnt, gy = gr.sy / cnt, gz = gr.sz / cnt;
    const double dx = gx - cam_x, dy = gy - cam_y;
    const double rho = std::hypot(dx, dy);
    if (!(rho > 1e-6)) continue;
    const double ux = dx / rho, uy = dy / rho;
    const double depth_sigma = gz * gz / fb * p.sigma_disparity;
    const double sigma = std::max(depth_sigma * rho / gz, 1e-6);
    const int64_t half = int64_t(std::ceil(p.n_sigma * sigma / step));
    const double h = 0.5 * res * (std::abs(ux) + std::abs(uy));
    for (int64_t k = -half; k <= half; ++k) {
      const double sk = rho + double(k) * step;
      if (!(sk > 0)) continue;
      const double x = cam_x + ux * sk, y = cam_y + uy * sk;
      const double fx = std::floor((x - g.ox) / res), fy = std::floor((y - g.oy) / res);
      const int64_t ix = int64_t(fx), iy = int64_t(fy);
      if (!inside(ix, iy)) continue;
      const double ccx = g.ox + (fx + 0.5) * res, ccy = g.oy + (fy + 0.5) * res;
      const double t_c = (ccx - cam_x) * ux + (ccy - cam_y) * uy;
      const double gap = std::max(std::abs(t_c - rho) - h, 0.0) / sigma;
      const double mass = std::exp(-0.5 * gap * gap);
      double& w = occ_w[std::size_t(iy) * g.width + std::size_t(ix)];
      if (mass > w) w = mass;
    }
  }
}

}  // namespace holoscene::grid
