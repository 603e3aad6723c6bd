// Everything of the cloud module that needs PCL, in one translation unit (PCL headers compile slowly):
// object boxes from depth (statistical outlier removal + organized Euclidean clustering) and gravity from depth
// (SAC segmentation of horizontal planes).
#include <pcl/console/print.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>

#include "holoscene/cloud/gravity.hpp"
#include "holoscene/cloud/object_box.hpp"

namespace holoscene::cloud {

namespace {

void check_depth(const cv::Mat& depth, const Eigen::Matrix3d& K) {
  if (depth.empty() || depth.type() != CV_32FC1)
    throw std::invalid_argument("depth must be a non-empty (H, W) float32 image in metres");
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || !K.allFinite())
    throw std::invalid_argument("K must be a finite pinhole matrix with fx, fy > 0");
}

struct BoxPoint {
  Eigen::Vector3f p;  // world
  int u, v;
  float r, g, b;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// Pixels of box `j` that another detection covers: a smaller box lying mostly inside it (the monitor on a desk,
// a book in a shelf) belongs to the other object, so it is left out of this one.
bool covered_by_nested(const std::vector<Eigen::Vector4d>& boxes, std::size_t j, int u, int v) {
  const Eigen::Vector4d& a = boxes[j];
  const double area_a = (a[2] - a[0]) * (a[3] - a[1]);
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    if (k == j) continue;
    const Eigen::Vector4d& b = boxes[k];
    if (u < b[0] || u >= b[2] || v < b[1] || v >= b[3]) continue;
    const double area_b = (b[2] - b[0]) * (b[3] - b[1]);
    if (area_b >= 0.5 * area_a) continue;
    const double ix = std::max(0.0, std::min(a[2], b[2]) - std::max(a[0], b[0]));
    const double iy = std::max(0.0, std::min(a[3], b[3]) - std::max(a[1], b[1]));
    if (ix * iy >= 0.8 * area_b) return true;
  }
  return false;
}

double box_area(const Eigen::Vector4d& b) { return (b[2] - b[0]) * (b[3] - b[1]); }

// Box j lies mostly inside a larger detection (a book in a shelf, a monitor on a desk): the wall behind it is
// the container's back or the room's wall beyond the container, which the container's own fit handles.
bool nested_in_larger(const std::vector<Eigen::Vector4d>& boxes, std::size_t j) {
  const Eigen::Vector4d& a = boxes[j];
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    const Eigen::Vector4d& b = boxes[k];
    if (k == j || box_area(b) <= box_area(a)) continue;
    const double ix = std::max(0.0, std::min(a[2], b[2]) - std::max(a[0], b[0]));
    const double iy = std::max(0.0, std::min(a[3], b[3]) - std::max(a[1], b[1]));
    if (ix * iy >= 0.8 * box_area(a)) return true;
  }
  return false;
}

// Room walls in the 2D box's margins are contiguous with furniture standing against them (a shelf, a sofa:
// +0.3 m per frame). A wall is a vertical plane (PCL SAC, plane parallel to z) holding a share of the box's
// points that (a) goes on outside the 2D box - most depth pixels of a margin band above, left or right of it
// lie on it - and (b) has the rest of the points on the camera's side. The object's own face fails (a) (it ends
// at the box's edge) or (b) (a counter's front face: its top lies behind it); a plane that fails is set aside
// and the next one is tried. Returns per point: 1 on a wall or behind one. The wall points stay for the
// clustering (a shelf's back panel, within the depth noise of the wall, holds its boards together) and are
// left out of the box itself.
std::vector<char> find_walls(const std::vector<BoxPoint>& pts, const cv::Mat& depth, const Eigen::Matrix3d& K,
                             const Eigen::Matrix3f& R, const Eigen::Vector3f& t, int x0, int y0, int x1, int y1,
                             int stride, const ObjectBoxConfig& cfg) {
  std::vector<char> wall(pts.size(), 0);
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  auto band = [&](double z) { return std::max(cfg.wall_band, cfg.wall_band_quadratic * z * z); };
  std::vector<int> cand(pts.size());  // points no tried plane has taken yet
  std::iota(cand.begin(), cand.end(), 0);
  int walls = 0;
  for (int tries = 0; walls < cfg.max_walls && tries < cfg.max_walls + 2 &&
                      static_cast<int>(cand.size()) >= 3 * cfg.min_cluster_points; ++tries) {
    std::vector<double> zs;
    zs.reserve(cand.size());
    for (int i : cand) zs.push_back(depth.at<float>(pts[i].v, pts[i].u));
    const double thr = band(percentile(zs, 0.5));
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    cloud->points.resize(cand.size());
    for (std::size_t i = 0; i < cand.size(); ++i) cloud->points[i].getVector3fMap() = pts[cand[i]].p;
    cloud->width = static_cast<std::uint32_t>(cand.size()), cloud->height = 1;
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PARALLEL_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setAxis(Eigen::Vector3f::UnitZ());
    seg.setEpsAngle(5.0 * M_PI / 180.0);
    seg.setDistanceThreshold(thr);
    seg.setMaxIterations(100);
    seg.setInputCloud(cloud);
    pcl::PointIndices inl;
    pcl::ModelCoefficients coef;
    seg.segment(inl, coef);
    if (coef.values.size() != 4 || inl.indices.size() < cfg.wall_min_fraction * pts.size()) break;
    Eigen::Vector3f n(coef.values[0], coef.values[1], coef.values[2]);
    float d = coef.values[3];
    const float nn = n.norm();
    n /= nn, d /= nn;
    if (n.dot(t) + d < 0) n = -n, d = -d;  // the camera's side is positive
    std::size_t front = 0, behind = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (wall[i]) continue;
      const double s = n.dot(pts[i].p) + d;
      front += s > thr, behind += s < -thr;
    }
    bool is_wall = static_cast<int>(front) >= cfg.min_cluster_points && front >= cfg.wall_front * (front + behind);
    // (a): margin bands of a quarter of the box's size beyond its top, left and right edges.
    const int bw = std::max(4 * stride, (x1 - x0) / 4), bh = std::max(4 * stride, (y1 - y0) / 4);
    const int rects[3][4] = {{x0, y0 - bh, x1, y0}, {x0 - bw, y0, x0, y1}, {x1, y0, x1 + bw, y1}};
    bool outside = false;
    for (const auto& r : rects) {
      if (!is_wall || outside) break;
      int valid = 0, on = 0;
      for (int v = std::max(0, r[1]); v < std::min(depth.rows, r[3]); v += stride)
        for (int u = std::max(0, r[0]); u < std::min(depth.cols, r[2]); u += stride) {
          const float z = depth.at<float>(v, u);
          if (!(z >= cfg.min_depth && z <= cfg.max_depth)) continue;
          const Eigen::Vector3f pc(static_cast<float>((u - cx) * z / fx), static_cast<float>((v - cy) * z / fy), z);
          ++valid;
          on += std::abs(n.dot(R * pc + t) + d) <= band(z);
        }
      outside = valid >= cfg.min_cluster_points && on >= cfg.wall_outside * valid;
    }
    std::vector<char> taken(pts.size(), 0);
    for (int i : inl.indices) taken[static_cast<std::size_t>(cand[static_cast<std::size_t>(i)])] = 1;
    if (is_wall && outside) {
      ++walls;
      for (std::size_t i = 0; i < pts.size(); ++i)
        if (taken[i] || n.dot(pts[i].p) + d <= thr) wall[i] = taken[i] = 1;
    }
    cand.erase(std::remove_if(cand.begin(), cand.end(), [&](int i) { return taken[static_cast<std::size_t>(i)] != 0; }),
               cand.end());
  }
  return wall;
}

// The floor of the frame: the densest 2 x plane_band world-z band around the lowest one holding floor_fraction
// of a strided sample of the whole depth image (NaN when none does: no floor in view).
double find_floor(const cv::Mat& depth, const Eigen::Matrix3d& K, const Eigen::Matrix3f& R, const Eigen::Vector3f& t,
                  const ObjectBoxConfig& cfg) {
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  const int stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(depth.total()) / 4000.0)));
  std::vector<double> zs;
  for (int v = stride / 2; v < depth.rows; v += stride)
    for (int u = stride / 2; u < depth.cols; u += stride) {
      const float z = depth.at<float>(v, u);
      if (!(z >= cfg.min_depth && z <= cfg.max_depth)) continue;
      const Eigen::Vector3f pc(static_cast<float>((u - cx) * z / fx), static_cast<float>((v - cy) * z / fy), z);
      zs.push_back((R * pc + t).z());
    }
  std::sort(zs.begin(), zs.end());
  const std::size_t need = std::max<std::size_t>(static_cast<std::size_t>(cfg.min_cluster_points),
                                                 static_cast<std::size_t>(std::ceil(cfg.floor_fraction * zs.size())));
  std::size_t best = 0, best_lo = 0;
  for (std::size_t lo = 0, hi = 0; lo < zs.size(); ++lo) {
    while (hi < zs.size() && zs[hi] - zs[lo] <= 2 * cfg.plane_band) ++hi;
    if (best >= need && zs[lo] > zs[best_lo] + 2 * cfg.plane_band) break;  // past the floor's peak
    if (hi - lo >= need && hi - lo > best) best = hi - lo, best_lo = lo;
  }
  return best >= need ? zs[best_lo + best / 2] : std::numeric_limits<double>::quiet_NaN();
}

// `owner` (CV_32S, or empty): per pixel, the detection whose cut-out took it (-1: none); pixels a smaller
// detection took are left out of box j. `cells` receives the kept cluster's pixels (u, v, stride).
ObjectBox fit_one(const cv::Mat& depth, const cv::Mat& rgb, const Eigen::Matrix3d& K, const Eigen::Matrix3f& R,
                  const Eigen::Vector3f& t, const std::vector<Eigen::Vector4d>& boxes, std::size_t j,
                  const ObjectBoxConfig& cfg, const cv::Mat& owner, double floor_z, std::vector<cv::Vec3i>* cells) {
  ObjectBox out;
  const double own_area = box_area(boxes[j]);
  const Eigen::Vector4d& bx = boxes[j];
  const int x0 = std::max(0, static_cast<int>(std::floor(bx[0]))), y0 = std::max(0, static_cast<int>(std::floor(bx[1])));
  const int x1 = std::min(depth.cols, static_cast<int>(std::ceil(bx[2]))), y1 = std::min(depth.rows, static_cast<int>(std::ceil(bx[3])));
  if (x1 <= x0 || y1 <= y0) return out;
  const double area = static_cast<double>(x1 - x0) * (y1 - y0);
  const int stride = std::max(1, static_cast<int>(std::ceil(std::sqrt(area / std::max(1, cfg.max_points)))));
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  const double cu = 0.5 * (bx[0] + bx[2]), cv_ = 0.5 * (bx[1] + bx[3]);
  const double hw = 0.5 * cfg.centre_fraction * (bx[2] - bx[0]), hh = 0.5 * cfg.centre_fraction * (bx[3] - bx[1]);
  std::vector<BoxPoint> pts;
  pts.reserve(static_cast<std::size_t>(area / (stride * stride)) + 4);
  std::vector<double> zc;
  const int gw = (x1 - x0 + stride - 1) / stride, gh = (y1 - y0 + stride - 1) / stride;
  // Grid cells left out because another detection holds them (nested boxes, pixels a smaller box claimed): in
  // the refit, clusters may link across them (the desk top above a chair and the desk's pedestal beside it).
  const bool bridge = !owner.empty() && cfg.refit_bridge > 0;
  std::vector<char> hole(bridge ? static_cast<std::size_t>(gw) * gh : 0, 0);
  for (int v = y0; v < y1; v += stride) {
    const float* drow = depth.ptr<float>(v);
    for (int u = x0; u < x1; u += stride) {
      const float z = drow[u];
      if (!(z >= cfg.min_depth && z <= cfg.max_depth)) continue;
      const std::size_t cell = static_cast<std::size_t>((v - y0) / stride) * gw + (u - x0) / stride;
      if (covered_by_nested(boxes, j, u, v)) {
        if (bridge) hole[cell] = 1;
        continue;
      }
      if (!owner.empty()) {
        const int k = owner.at<int>(v, u);
        if (k >= 0 && k != static_cast<int>(j) && box_area(boxes[static_cast<std::size_t>(k)]) < own_area) {
          if (bridge) hole[cell] = 1;
          continue;
        }
      }
      const Eigen::Vector3f pc(static_cast<float>((u - cx) * z / fx), static_cast<float>((v - cy) * z / fy), z);
      BoxPoint bp{R * pc + t, u, v, 0.f, 0.f, 0.f};
      if (!rgb.empty()) {
        const cv::Vec3b c = rgb.at<cv::Vec3b>(v, u);
        bp.r = c[0], bp.g = c[1], bp.b = c[2];
      }
      pts.push_back(bp);
    }
  }
  if (static_cast<int>(pts.size()) < cfg.min_cluster_points) return out;
  auto central = [&](const BoxPoint& q) { return std::abs(q.u - cu) <= hw && std::abs(q.v - cv_) <= hh; };

  // A supporting horizontal plane (desk top under a cup, the floor under a chair): the densest z band below the
  // box centre's median height holding a good share of the points. Removed with everything below. Searched
  // only below the centre: a thin object (a keyboard, a mouse) is itself the densest band of its box, and the
  // desk top around it then stayed and joined it.
  double plane_z = std::numeric_limits<double>::quiet_NaN();
  {
    for (const auto& q : pts)
      if (central(q)) zc.push_back(q.p.z());
    const double z_centre = zc.empty() ? std::numeric_limits<double>::quiet_NaN() : percentile(zc, 0.5);
    std::vector<double> zs;
    for (const auto& q : pts)
      if (q.p.z() < z_centre - cfg.plane_band) zs.push_back(q.p.z());
    std::sort(zs.begin(), zs.end());
    std::size_t best = 0, best_lo = 0;
    for (std::size_t lo = 0, hi = 0; lo < zs.size(); ++lo) {
      while (hi < zs.size() && zs[hi] - zs[lo] <= 2 * cfg.plane_band) ++hi;
      if (hi - lo > best) best = hi - lo, best_lo = lo;
    }
    if (best > 0 && best >= cfg.min_plane_fraction * pts.size()) {
      const double zp = zs[best_lo + best / 2];
      std::vector<BoxPoint> above;
      for (const auto& q : pts)
        if (q.p.z() > zp + cfg.plane_band) above.push_back(q);
      if (static_cast<int>(above.size()) >= cfg.min_cluster_points) pts.swap(above), plane_z = zp;
    }
    // The frame's floor, below the box's centre, goes too: around large furniture it is too small a share of the
    // box to be found above, and it joined the object's base (+0.1-0.4 m on the sides it is seen from).
    if (std::isfinite(floor_z) && floor_z < z_centre - cfg.plane_band && !(plane_z > floor_z + cfg.plane_band)) {
      std::vector<BoxPoint> above;
      for (const auto& q : pts)
        if (q.p.z() > floor_z + cfg.plane_band) above.push_back(q);
      if (static_cast<int>(above.size()) >= cfg.min_cluster_points) {
        if (!std::isfinite(plane_z)) plane_z = floor_z;
        pts.swap(above);
      }
    }
  }

  const std::vector<char> wall = cfg.max_walls > 0 && !nested_in_larger(boxes, j) ? find_walls(pts, depth, K, R, t, x0, y0, x1, y1, stride, cfg)
                                                    : std::vector<char>(pts.size(), 0);

  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->points.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) cloud->points[i].getVector3fMap() = pts[i].p;
  cloud->width = static_cast<std::uint32_t>(pts.size()), cloud->height = 1, cloud->is_dense = true;

  std::vector<int> kept;
  if (static_cast<int>(pts.size()) > cfg.outlier_neighbours + 1) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(cfg.outlier_neighbours);
    sor.setStddevMulThresh(cfg.outlier_stddev);
    sor.filter(kept);
  } else {
    kept.resize(pts.size());
    std::iota(kept.begin(), kept.end(), 0);
  }
  if (static_cast<int>(kept.size()) < cfg.min_cluster_points) return out;

  // Euclidean clustering over the strided pixel grid (organized neighbourhood, 8-connected): two neighbouring
  // kept points join when they are closer than max(tolerance, spacing x the sampled pixel spacing stride x z /
  // fx). A surface seen at a grazing angle (a desk top from standing height, up to ~80 deg) puts its samples
  // several pixel spacings apart, so it stays one cluster; a small object sampled densely is cut from a
  // neighbour or a board 5 cm away (a depth-relative tolerance joined them: 16 cm at 2 m).
  std::vector<int> grid(static_cast<std::size_t>(gw) * gh, -1);
  for (int i : kept) grid[static_cast<std::size_t>((pts[i].v - y0) / stride) * gw + (pts[i].u - x0) / stride] = i;
  std::vector<int> parent(pts.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  const double rel = cfg.cluster_spacing * stride / fx;
  for (int gy = 0; gy < gh; ++gy)
    for (int gx = 0; gx < gw; ++gx) {
      const int a = grid[static_cast<std::size_t>(gy) * gw + gx];
      if (a < 0) continue;
      const double za = depth.at<float>(pts[a].v, pts[a].u);
      static const int nb[4][2] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}};
      for (const auto& o : nb) {
        // Across k - 1 held cells the tolerance grows by two sampled spacings a cell (a surface up to 60 deg
        // from facing the camera); a cell without depth, or one removed with the plane or as an outlier, ends it.
        for (int k = 1; k <= (bridge ? cfg.refit_bridge + 1 : 1); ++k) {
          const int nx = gx + k * o[0], ny = gy + k * o[1];
          if (nx < 0 || nx >= gw || ny >= gh) break;
          const std::size_t cell = static_cast<std::size_t>(ny) * gw + nx;
          const int b = grid[cell];
          if (b < 0) {
            if (bridge && hole[cell]) continue;
            break;
          }
          const double thr = std::max(cfg.cluster_tolerance, rel * za) + 2.0 * (k - 1) * stride * za / fx;
          if ((pts[a].p - pts[b].p).squaredNorm() < thr * thr) parent[find(a)] = find(b);
          break;
        }
      }
    }
  std::vector<pcl::PointIndices> clusters;
  {
    std::vector<int> slot(pts.size(), -1);
    for (int i : kept) {
      const int r = find(i);
      if (slot[r] < 0) slot[r] = static_cast<int>(clusters.size()), clusters.emplace_back();
      clusters[slot[r]].indices.push_back(i);
    }
    clusters.erase(std::remove_if(clusters.begin(), clusters.end(),
                                  [&](const pcl::PointIndices& c) {
                                    return static_cast<int>(c.indices.size()) < cfg.min_cluster_points;
                                  }),
                   clusters.end());
  }
  if (clusters.empty()) return out;

  // Dominant cluster nearest the box centre: many points, many of them in the central window, and near the
  // camera (the object stands in front of what is seen around or through it: a wall under a desk).
  double best_score = -1;
  const pcl::PointIndices* chosen = nullptr;
  for (const auto& c : clusters) {
    int n_central = 0;
    std::vector<double> zc_;
    zc_.reserve(c.indices.size());
    int n_own = 0;
    for (int i : c.indices) {
      if (wall[static_cast<std::size_t>(i)]) continue;
      ++n_own;
      n_central += central(pts[i]) ? 1 : 0;
      zc_.push_back(depth.at<float>(pts[i].v, pts[i].u));
    }
    if (n_own < cfg.min_cluster_points) continue;
    const double zm = std::max(0.1, percentile(zc_, 0.5));
    const double score = (static_cast<double>(n_own) + 4.0 * n_central) / (zm * zm);
    if (score > best_score) best_score = score, chosen = &c;
  }
  if (chosen == nullptr) return out;
  std::vector<int> idx;  // the chosen cluster without the walls' points
  for (int i : chosen->indices)
    if (!wall[static_cast<std::size_t>(i)]) idx.push_back(i);
  std::vector<cv::Point2f> xy;
  std::vector<double> zz;
  xy.reserve(idx.size()), zz.reserve(idx.size());
  Eigen::Vector3d rgb_sum = Eigen::Vector3d::Zero();
  for (int i : idx) {
    xy.emplace_back(pts[i].p.x(), pts[i].p.y());
    zz.push_back(pts[i].p.z());
    rgb_sum += Eigen::Vector3d(pts[i].r, pts[i].g, pts[i].b);
  }
  const cv::RotatedRect rect = cv::minAreaRect(xy);
  double z_lo = percentile(zz, 0.02), z_hi = percentile(zz, 0.98);
  if (std::isfinite(plane_z) && z_lo - plane_z < 4 * cfg.plane_band) z_lo = plane_z;  // it rests on the plane
  const double min_side = 0.01;
  out.valid = true;
  out.center = Eigen::Vector3d(rect.center.x, rect.center.y, 0.5 * (z_lo + z_hi));
  out.size = Eigen::Vector3d(std::max<double>(rect.size.width, min_side), std::max<double>(rect.size.height, min_side),
                             std::max(z_hi - z_lo, min_side));
  out.yaw = rect.angle * M_PI / 180.0;
  out.mean_rgb = rgb.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(rgb_sum / static_cast<double>(idx.size()));
  out.points = static_cast<int>(idx.size());
  if (cells != nullptr)
    for (int i : idx) cells->emplace_back(pts[i].u, pts[i].v, stride);
  return out;
}

// One pixel, one object: a box whose kept cluster lies mostly on pixels that a smaller detection's cut-out took
// (a desk box whose nearest, most central cluster is the chair in front of it) is fitted again without them.
void refit_claimed(const cv::Mat& depth, const cv::Mat& rgb, const Eigen::Matrix3d& K, const Eigen::Matrix3f& R,
                   const Eigen::Vector3f& t, const std::vector<Eigen::Vector4d>& boxes, const ObjectBoxConfig& cfg,
                   const std::vector<std::vector<cv::Vec3i>>& cells, double floor_z, std::vector<ObjectBox>& out) {
  const std::size_t n = boxes.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return box_area(boxes[a]) < box_area(boxes[b]); });
  cv::Mat owner(depth.size(), CV_32S, cv::Scalar(-1));
  for (std::size_t k : order)  // smaller boxes claim first
    for (const auto& c : cells[k])
      for (int v = c[1]; v < std::min(depth.rows, c[1] + c[2]); ++v) {
        int* row = owner.ptr<int>(v);
        for (int u = c[0]; u < std::min(depth.cols, c[0] + c[2]); ++u)
          if (row[u] < 0) row[u] = static_cast<int>(k);
      }
  for (std::size_t j = 0; j < n; ++j) {
    if (!out[j].valid || cells[j].empty()) continue;
    std::size_t claimed = 0;
    for (const auto& c : cells[j]) {
      const int k = owner.at<int>(c[1], c[0]);
      claimed += k >= 0 && static_cast<std::size_t>(k) != j && box_area(boxes[static_cast<std::size_t>(k)]) < box_area(boxes[j]);
    }
    if (2 * claimed < cells[j].size()) continue;
    const ObjectBox again = fit_one(depth, rgb, K, R, t, boxes, j, cfg, owner, floor_z, nullptr);
    if (again.valid) out[j] = again;
  }
}

}  // namespace

std::vector<ObjectBox> fit_object_boxes(const cv::Mat& depth, const cv::Mat& rgb, const Eigen::Matrix3d& K,
                                        const Eigen::Matrix4d& T_world_cam,
                                        const std::vector<Eigen::Vector4d>& boxes, const ObjectBoxConfig& config) {
  check_depth(depth, K);
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // RANSAC notes on tiny walls are not errors
  if (!rgb.empty() && (rgb.type() != CV_8UC3 || rgb.size() != depth.size()))
    throw std::invalid_argument("rgb must be an (H, W, 3) uint8 image of the depth image's size");
  if (!T_world_cam.allFinite()) throw std::invalid_argument("T_world_cam must be finite");
  if (config.max_points < 1 || config.min_cluster_points < 1 || !(config.cluster_tolerance > 0) ||
      config.outlier_neighbours < 1 || !(config.plane_band > 0) || !(config.cluster_spacing >= 0) ||
      config.max_walls < 0 || !(config.wall_band > 0) || !(config.wall_band_quadratic >= 0) ||
      !(config.wall_min_fraction >= 0) || !(config.wall_outside >= 0) || !(config.wall_front >= 0) ||
      config.refit_bridge < 0 || config.refit_bridge > 1000 || !(config.floor_fraction >= 0 && config.floor_fraction <= 1))
    throw std::invalid_argument("ObjectBoxConfig: max_points, min_cluster_points, outlier_neighbours, "
                                "cluster_tolerance, plane_band and wall_band must be positive; cluster_spacing, "
                                "max_walls, wall_band_quadratic, wall_min_fraction, wall_outside, wall_front >= 0; "
                                "refit_bridge in [0, 1000]; floor_fraction in [0, 1]");
  for (std::size_t j = 0; j < boxes.size(); ++j)
    if (!boxes[j].allFinite() || boxes[j][2] < boxes[j][0] || boxes[j][3] < boxes[j][1])
      throw std::invalid_argument("boxes[" + std::to_string(j) + "] must be finite [x0, y0, x1, y1] with x1 >= x0, y1 >= y0");
  const Eigen::Matrix3f R = T_world_cam.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_world_cam.topRightCorner<3, 1>().cast<float>();
  std::vector<ObjectBox> out(boxes.size());
  const int n = static_cast<int>(boxes.size());
  const double floor_z = n > 0 && config.floor_fraction > 0 ? find_floor(depth, K, R, t, config)
                                                            : std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<cv::Vec3i>> cells(boxes.size());
  const cv::Mat none;
#pragma omp parallel for schedule(dynamic)
  for (int j = 0; j < n; ++j)
    out[j] = fit_one(depth, rgb, K, R, t, boxes, static_cast<std::size_t>(j), config, none, floor_z,
                     config.one_owner ? &cells[static_cast<std::size_t>(j)] : nullptr);
  if (config.one_owner && n > 1) refit_claimed(depth, rgb, K, R, t, boxes, config, cells, floor_z, out);
  return out;
}

GravityEstimate estimate_gravity(const cv::Mat& depth, const Eigen::Matrix3d& K, const Eigen::Vector3d& prior_up_cam,
                                 const GravityConfig& cfg) {
  check_depth(depth, K);
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // RANSAC's "collinear sample" notes are not errors
  if (!prior_up_cam.allFinite() || prior_up_cam.norm() < 1e-9)
    throw std::invalid_argument("prior_up_cam must be a finite non-zero vector");
  if (cfg.max_points < 3 || cfg.max_planes < 1 || !(cfg.distance_threshold > 0) || cfg.iterations < 1)
    throw std::invalid_argument("GravityConfig: max_points >= 3, max_planes >= 1, distance_threshold > 0, iterations >= 1");
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  const int stride = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(depth.total()) / cfg.max_points))));
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (int v = 0; v < depth.rows; v += stride)
    for (int u = 0; u < depth.cols; u += stride) {
      const float z = depth.at<float>(v, u);
      if (!(z >= cfg.min_depth && z <= cfg.max_depth)) continue;
      cloud->points.emplace_back(static_cast<float>((u - cx) * z / fx), static_cast<float>((v - cy) * z / fy), z);
    }
  // The seed decides the order RANSAC draws from (PCL's own generator has a fixed seed).
  std::mt19937 rng(static_cast<std::uint32_t>(cfg.seed));
  std::shuffle(cloud->points.begin(), cloud->points.end(), rng);
  cloud->width = static_cast<std::uint32_t>(cloud->points.size()), cloud->height = 1;
  GravityEstimate est;
  const std::size_t total = cloud->points.size();
  if (total < 10) return est;
  const Eigen::Vector3d prior = prior_up_cam.normalized();
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(prior.cast<float>());
  seg.setEpsAngle(cfg.max_tilt_deg * M_PI / 180.0);
  seg.setDistanceThreshold(cfg.distance_threshold);
  seg.setMaxIterations(cfg.iterations);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  std::size_t used = 0;
  double lowest = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < cfg.max_planes && cloud->points.size() >= 10; ++k) {
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coef;
    seg.setInputCloud(cloud);
    seg.segment(inliers, coef);
    if (inliers.indices.size() < cfg.min_inlier_fraction * total || coef.values.size() != 4) break;
    Eigen::Vector3d n(coef.values[0], coef.values[1], coef.values[2]);
    double d = coef.values[3];
    const double norm = n.norm();
    n /= norm, d /= norm;
    if (n.dot(prior) < 0) n = -n, d = -d;
    // Horizontal planes agree with each other; a slanted surface that passed the loose prior test does not.
    if (k == 0) first = n;
    if (n.dot(first) > std::cos(8.0 * M_PI / 180.0)) {
      sum += static_cast<double>(inliers.indices.size()) * n;
      used += inliers.indices.size();
      ++est.planes;
      lowest = std::max(lowest, d);  // camera height above the plane = d for an upward normal
    }
    // Remove the inliers and look for the next plane.
    std::vector<char> drop(cloud->points.size(), 0);
    for (int i : inliers.indices) drop[static_cast<std::size_t>(i)] = 1;
    pcl::PointCloud<pcl::PointXYZ>::Ptr rest(new pcl::PointCloud<pcl::PointXYZ>);
    for (std::size_t i = 0; i < cloud->points.size(); ++i)
      if (!drop[i]) rest->points.push_back(cloud->points[i]);
    rest->width = static_cast<std::uint32_t>(rest->points.size()), rest->height = 1;
    cloud = rest;
  }
  if (used == 0) return est;
  est.valid = true;
  est.up_cam = sum.normalized();
  est.floor_height = lowest;
  est.inlier_fraction = static_cast<double>(used) / static_cast<double>(total);
  return est;
}

}  // namespace holoscene::cloud
