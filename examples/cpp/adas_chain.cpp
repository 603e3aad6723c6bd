// The per-frame C++ chain an embedded ADAS stack calls, on one simulated frame (make_frame.py):
//
//   stereo pair ------> SGM disparity
//   laser scan -------> ICP against the previous scan (ego-motion) -> rolling occupancy grid update
//   pedestrian boxes -> HOG scores (hypothesis mode) -> with the scene regions: context NBP re-weighting
//
// Usage: adas_chain FRAME_DIR [--out DIR] [--repeat N] [--threads N]
// Prints the time of each stage (median over N runs); --out writes disparity.npy, grid_log_odds.npy and
// result.json (ICP pose, HOG boxes and scores, NBP ratios, scores and root belief) for comparison.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "context_nbp.hpp"
#include "frame_io.hpp"
#include "holoscene/core/threads.hpp"
#include "holoscene/detect/hog.hpp"
#include "holoscene/grid/occupancy_grid.hpp"
#include "holoscene/registration/icp2d.hpp"
#include "holoscene/stereo/sgm.hpp"

namespace hs = holoscene;
using frame_io::need;
using frame_io::number;

// ---- settings read from frame.json -----------------------------------------------------------------------
static hs::stereo::SGMParams sgm_params(const cv::FileNode& n) {
  hs::stereo::SGMParams p;  // every field by its name (the list is the core's HOLOSCENE_SGM_PARAM_FIELDS)
#define READ_FIELD(type, name, value) p.name = static_cast<type>(number(n, #name));
  HOLOSCENE_SGM_PARAM_FIELDS(READ_FIELD)
#undef READ_FIELD
  return p;
}

static hs::registration::ICP2DConfig icp_config(const cv::FileNode& n) {
  hs::registration::ICP2DConfig c;
  const std::string method = static_cast<std::string>(need(n, "method"));
  using hs::registration::ICPMethod;
  c.method = method == "point_to_point" ? ICPMethod::PointToPoint : ICPMethod::PointToLine;
  c.max_correspondence_distance = number(n, "max_correspondence_distance");
  c.trim_fraction = number(n, "trim_fraction");
  c.max_iterations = static_cast<int>(number(n, "max_iterations"));
  c.tolerance_translation = number(n, "tolerance_translation");
  c.tolerance_rotation = number(n, "tolerance_rotation");
  c.min_inlier_ratio = number(n, "min_inlier_ratio");
  c.min_inliers = static_cast<int>(number(n, "min_inliers"));
  c.max_rmse = number(n, "max_rmse");
  c.min_degeneracy = number(n, "min_degeneracy");
  c.validate();
  return c;
}

static hs::detect::HOGConfig hog_config(const cv::FileNode& n) {
  hs::detect::HOGConfig c;
  c.upscale = number(n, "upscale"), c.scale_step = number(n, "scale_step");
  c.stride = static_cast<int>(number(n, "stride")), c.border = static_cast<int>(number(n, "border"));
  c.hit_threshold = number(n, "hit_threshold"), c.nms_iou = number(n, "nms_iou");
  c.min_height = number(n, "min_height"), c.max_height = number(n, "max_height");
  c.calibration_slope = number(n, "calibration_slope"), c.calibration_offset = number(n, "calibration_offset");
  return c;
}

static hs::grid::SensorModel sensor_model(const cv::FileNode& n) {
  hs::grid::SensorModel m;
  m.prob_hit = number(n, "prob_hit"), m.prob_miss = number(n, "prob_miss");
  m.clamp_min = number(n, "clamp_min"), m.clamp_max = number(n, "clamp_max");
  m.clear_no_return = static_cast<int>(need(n, "clear_no_return")) != 0, m.min_range = number(n, "min_range");
  return m;
}

// ---- laser helpers (as holoscene.registration.odometry) ---------------------------------------------------
// Valid returns of a scan as x y interleaved points in the laser frame, moved by T (laser -> world).
static std::vector<double> scan_points(const std::vector<double>& r, const std::vector<double>& a, double max_range,
                                       double min_range, const Eigen::Matrix3d& T = Eigen::Matrix3d::Identity()) {
  std::vector<double> xy;
  for (std::size_t i = 0; i < r.size(); ++i) {
    if (!std::isfinite(r[i]) || !std::isfinite(a[i]) || r[i] <= min_range || r[i] >= max_range) continue;
    const double x = r[i] * std::cos(a[i]), y = r[i] * std::sin(a[i]);
    xy.insert(xy.end(), {x * T(0, 0) + y * T(0, 1) + T(0, 2), x * T(1, 0) + y * T(1, 1) + T(1, 2)});
  }
  return xy;
}

// SE(2) of (x, y, theta), and a pose re-orthonormalised through its (x, y, theta).
static Eigen::Matrix3d se2(const std::vector<double>& p) {
  if (p.size() != 3) throw std::invalid_argument("frame.json: a pose needs 3 numbers (x, y, theta)");
  Eigen::Matrix3d T;
  T << std::cos(p[2]), -std::sin(p[2]), p[0], std::sin(p[2]), std::cos(p[2]), p[1], 0, 0, 1;
  return T;
}
static Eigen::Matrix3d orthonormal(const Eigen::Matrix3d& T) {
  return se2({T(0, 2), T(1, 2), std::atan2(T(1, 0), T(0, 0))});
}

// The first point of every voxel x voxel cell, in order (the local map's downsampling).
static std::vector<double> voxel_downsample(const std::vector<double>& xy, double voxel) {
  std::unordered_set<long long> seen;
  std::vector<double> out;
  for (std::size_t i = 0; i < xy.size(); i += 2) {
    const auto kx = static_cast<long long>(std::floor(xy[i] / voxel));
    const auto ky = static_cast<long long>(std::floor(xy[i + 1] / voxel));
    if (seen.insert((kx << 32) ^ (ky & 0xFFFFFFFFLL)).second) out.insert(out.end(), {xy[i], xy[i + 1]});
  }
  return out;
}

// ---- timing --------------------------------------------------------------------------------------------
// Wall time and process CPU time (all threads): on a shared machine the two tell load from work.
using Clock = std::chrono::steady_clock;
struct Lap {
  Clock::time_point wall = Clock::now();
  std::clock_t cpu = std::clock();
};
struct Times { std::vector<double> wall, cpu; };
static void record(Times& t, const Lap& start) {
  t.wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start.wall).count());
  t.cpu.push_back(1000.0 * double(std::clock() - start.cpu) / CLOCKS_PER_SEC);
}
static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Outputs {
  cv::Mat disparity, grid;
  Eigen::Matrix3d T_world_laser;
  bool icp_used = false;
  hs::registration::ICP2DResult icp;
  std::vector<hs::detect::HOGDetection> hog_scored, hog_detections;
  std::vector<nbp::Detection> detections;
  nbp::Result context;
};

// --out: the arrays as .npy, everything else in result.json (numbers with 17 digits: exact doubles).
static void write_results(const std::string& out, const Outputs& o) {
  using frame_io::JsonObject, frame_io::json_array, frame_io::json_list, frame_io::json_number, frame_io::json_string;
  frame_io::write_npy(out + "/disparity.npy", o.disparity);
  frame_io::write_npy(out + "/grid_log_odds.npy", o.grid);
  const Eigen::Matrix3d& T = o.T_world_laser;  // written column by column (Eigen's storage order)
  const std::string icp = JsonObject()
                              .add("T_world_laser", json_list(std::vector<double>(T.data(), T.data() + 9)))
                              .add("converged", o.icp.converged ? "true" : "false")
                              .add("used", o.icp_used ? "true" : "false")
                              .add("iterations", std::to_string(o.icp.iterations))
                              .str();
  auto hog = [&](const std::vector<hs::detect::HOGDetection>& d) {
    return JsonObject()
        .add("boxes", json_array(d, [](const auto& x) { return json_list(x.box); }))
        .add("svm_scores", json_array(d, [](const auto& x) { return json_number(x.svm_score); }))
        .add("scores", json_array(d, [](const auto& x) { return json_number(x.score); }))
        .str();
  };
  std::vector<std::string> dets;
  for (std::size_t i = 0; i < o.detections.size(); ++i)
    dets.push_back(JsonObject()
                       .add("category", json_string(o.detections[i].category))
                       .add("box", json_list(o.detections[i].box))
                       .add("score_raw", json_number(o.detections[i].score))
                       .add("ratio", json_number(o.context.ratio[i]))
                       .add("score", json_number(o.context.score[i]))
                       .str());
  JsonObject configuration;
  for (const auto& [c, k] : o.context.configuration) configuration.add(c, std::to_string(k));
  std::string root = "null";
  if (o.context.has_root) {
    const nbp::Belief& b = o.context.root;
    root = JsonObject()
               .add("classes", json_array(b.classes, json_string))
               .add("index", json_array(b.index, [](const auto& idx) { return json_list(idx); }))
               .add("weight", json_list(b.weight))
               .str();
  }
  const std::string context = JsonObject()
                                  .add("detections", json_array(dets, [](const std::string& d) { return "\n  " + d; }))
                                  .add("configuration", configuration.str())
                                  .add("root", root)
                                  .add("horizon", json_number(o.context.horizon))
                                  .str();
  std::ofstream f(out + "/result.json");
  f << JsonObject()
           .add("icp", icp)
           .add("hog", JsonObject().add("scored", hog(o.hog_scored)).add("detections", hog(o.hog_detections)).str())
           .add("context", context)
           .str()
    << "\n";
  if (!f) throw std::runtime_error("cannot write " + out + "/result.json");
}

int main(int argc, char** argv) try {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s FRAME_DIR [--out DIR] [--repeat N] [--threads N]\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  std::string out_dir;
  int repeat = 5, threads = 2;
  auto positive = [](const std::string& flag, const char* text) {
    char* end = nullptr;
    const long v = std::strtol(text, &end, 10);
    if (*end != '\0' || v < 1 || v > 1000000) throw std::invalid_argument(flag + " must be a positive integer");
    return static_cast<int>(v);
  };
  for (int i = 2; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (i + 1 == argc) throw std::invalid_argument(flag + " needs a value");
    if (flag == "--out") out_dir = argv[i + 1];
    else if (flag == "--repeat") repeat = positive(flag, argv[i + 1]);
    else if (flag == "--threads") threads = positive(flag, argv[i + 1]);
    else throw std::invalid_argument("unknown flag " + flag);
  }
  hs::set_num_threads(threads);

  // ---- the frame: images, frame.json -------------------------------------------------------------------
  const cv::Mat left = cv::imread(dir + "/left.png", cv::IMREAD_COLOR);
  const cv::Mat right = cv::imread(dir + "/right.png", cv::IMREAD_COLOR);
  if (left.empty() || right.empty())
    throw std::invalid_argument("FRAME_DIR: cannot read left.png / right.png in " + dir);
  cv::FileStorage fs(dir + "/frame.json", cv::FileStorage::READ);
  if (!fs.isOpened()) throw std::invalid_argument("FRAME_DIR: cannot read frame.json in " + dir);
  const cv::FileNode root = fs.root(), laser = need(root, "laser"), grid_node = need(root, "grid");
  const std::vector<double> angles = frame_io::numbers(laser, "angles"), ranges = frame_io::numbers(laser, "ranges"),
                            ranges_prev = frame_io::numbers(laser, "ranges_prev");
  const double max_range = number(laser, "max_range"), min_range = number(laser, "min_range");
  const double max_dt = number(laser, "max_correction_translation"), max_dr = number(laser, "max_correction_rotation");
  const Eigen::Matrix3d T_base_laser = frame_io::matrix3(laser, "T_base_laser");
  // LaserOdometry's poses: the previous scan at its odometry pose, the current one predicted by the increment.
  const std::vector<double> odom_prev = frame_io::numbers(laser, "odom_prev"), odom = frame_io::numbers(laser, "odom");
  const Eigen::Matrix3d T_prev = orthonormal(se2(odom_prev));
  const Eigen::Matrix3d T_pred = orthonormal(T_prev * (se2(odom_prev).inverse() * se2(odom)));
  std::vector<Eigen::Vector4d> hypotheses;
  for (const auto& b : frame_io::rows(root, "hypotheses")) hypotheses.emplace_back(b.at(0), b.at(1), b.at(2), b.at(3));
  std::vector<nbp::Detection> regions;
  for (const cv::FileNode& r : need(root, "regions")) {
    std::vector<double> b;
    r["box"] >> b;
    regions.push_back({static_cast<std::string>(r["category"]), Eigen::Vector4d(b.at(0), b.at(1), b.at(2), b.at(3)),
                       static_cast<double>(r["score"])});
  }

  // ---- built once, kept across frames (no per-frame allocation in SGM after the first frame) -------------
  const hs::stereo::SGM sgm(sgm_params(need(root, "sgm")));
  const hs::registration::ICP2DConfig icp_cfg = icp_config(need(root, "icp"));
  const bool point_to_line = icp_cfg.method == hs::registration::ICPMethod::PointToLine;
  const int normal_neighbors = point_to_line ? int(number(need(root, "icp"), "normal_neighbors")) : 0;
  const hs::detect::HOGPedestrianDetector hog(hog_config(need(root, "hog")));
  const nbp::Model model = nbp::read_model(need(root, "context"));
  cv::Mat grey_l, grey_r, left_rgb;
  cv::cvtColor(left, grey_l, cv::COLOR_BGR2GRAY);  // imread gives BGR; the Python side converts RGB -> grey
  cv::cvtColor(right, grey_r, cv::COLOR_BGR2GRAY);
  // HOG keeps the channel of the largest gradient, the first one on a tie: RGB, as holoscene reads images.
  cv::cvtColor(left, left_rgb, cv::COLOR_BGR2RGB);

  const char* stages[] = {"sgm", "icp", "grid", "hog", "nbp"};
  std::map<std::string, Times> ms;
  Outputs o;
  for (int run = 0; run < repeat; ++run) {
    // The previous frame's state (not timed): its scan in the grid and as the ICP target (the local map of
    // holoscene's LaserOdometry: the scan in the world frame, downsampled to voxels).
    std::vector<double> origin;
    frame_io::need(grid_node, "origin") >> origin;
    hs::grid::OccupancyGrid grid(number(grid_node, "resolution"), number(grid_node, "width_m"),
                                 number(grid_node, "height_m"), Eigen::Vector2d(origin.at(0), origin.at(1)),
                                 sensor_model(grid_node));
    grid.insert_scan(ranges_prev.data(), angles.data(), angles.size(), T_base_laser, max_range);
    const std::vector<double> prev_world = scan_points(ranges_prev, angles, max_range, min_range, T_prev);
    const std::vector<double> target_xy = voxel_downsample(prev_world, number(laser, "voxel"));
    const hs::registration::ICP2DTarget target(target_xy.data(), target_xy.size() / 2, normal_neighbors);

    // 1. SGM disparity (CV_32F, NaN = invalid) of the grey pair.
    Lap t0;
    o.disparity = sgm.compute(grey_l, grey_r);
    record(ms["sgm"], t0);

    // 2. ICP of this scan against the previous one, from the odometry prediction; a correction that is too
    //    large is rejected (the prediction is kept), as LaserOdometry does.
    t0 = Lap();
    const std::vector<double> xy = scan_points(ranges, angles, max_range, min_range);
    o.icp = hs::registration::icp2d(xy.data(), xy.size() / 2, target, T_pred, icp_cfg);
    o.T_world_laser = T_pred;
    o.icp_used = false;
    if (o.icp.converged) {
      const Eigen::Matrix3d D = T_pred.inverse() * o.icp.T_target_source;
      if (std::hypot(D(0, 2), D(1, 2)) <= max_dt && std::abs(std::atan2(D(1, 0), D(0, 0))) <= max_dr)
        o.T_world_laser = o.icp.T_target_source, o.icp_used = true;
    }
    record(ms["icp"], t0);

    // 3. Rolling vehicle-centred grid: moved by the ego-motion, then the scan inserted.
    t0 = Lap();
    const Eigen::Matrix3d T_base_prev = T_prev * T_base_laser.inverse();
    const Eigen::Matrix3d T_base = o.T_world_laser * T_base_laser.inverse();
    grid.move(T_base.inverse() * T_base_prev);
    grid.insert_scan(ranges.data(), angles.data(), angles.size(), T_base_laser, max_range);
    record(ms["grid"], t0);
    o.grid = cv::Mat(grid.height(), grid.width(), CV_32F, const_cast<float*>(grid.log_odds_data())).clone();

    // 4. HOG on the pedestrian hypotheses: every box scored (no threshold), and the detections (threshold, NMS).
    t0 = Lap();
    o.hog_detections = hog.detect_windows(left_rgb, hypotheses);
    record(ms["hog"], t0);
    o.hog_scored = hog.score_windows(left_rgb, hypotheses);  // for the comparison only, not timed

    // 5. Context: the pedestrians and the scene regions re-weighted by the NBP over the learned tree.
    t0 = Lap();
    o.detections.clear();
    for (const auto& d : o.hog_detections) o.detections.push_back({"pedestrian", d.box, d.score});
    o.detections.insert(o.detections.end(), regions.begin(), regions.end());
    o.context = nbp::infer(model, o.detections, left.cols, left.rows);
    record(ms["nbp"], t0);
  }

  std::printf("frame %s: %dx%d, %zu beams, %zu hypotheses, %zu detections; %d run(s), %d thread(s)\n", dir.c_str(),
              left.cols, left.rows, angles.size(), hypotheses.size(), o.detections.size(), repeat, threads);
  std::printf("  stage    wall ms   (min)     cpu ms   (medians over the runs)\n");
  double total = 0.0, total_cpu = 0.0;
  for (const char* s : stages) {
    const Times& t = ms[s];
    total += median(t.wall), total_cpu += median(t.cpu);
    const double fastest = *std::min_element(t.wall.begin(), t.wall.end());
    std::printf("  %-5s %9.3f %8.3f %10.3f\n", s, median(t.wall), fastest, median(t.cpu));
  }
  std::printf("  total %9.3f %8s %10.3f  per frame\n", total, "", total_cpu);
  std::printf("ICP: %s, %d iterations, laser at x %.3f y %.3f; HOG: %zu of %zu hypotheses are pedestrians\n",
              o.icp.status.c_str(), o.icp.iterations, o.T_world_laser(0, 2), o.T_world_laser(1, 2),
              o.hog_detections.size(), hypotheses.size());
  if (!out_dir.empty()) write_results(out_dir, o);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "adas_chain: %s\n", e.what());
  return 1;
}
