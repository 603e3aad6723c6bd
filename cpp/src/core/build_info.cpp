#include "holoscene/core/build_info.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <octomap/octomap.h>
#include <sstream>

extern "C" {
#include <apriltag/tag36h11.h>
}

namespace holoscene {

#if HOLOSCENE_WITH_PCL
// Defined in build_info_pcl.cpp so that PCL's heavy headers live in a single translation unit.
DependencyInfo probe_pcl();
#endif

bool with_pcl() { return HOLOSCENE_WITH_PCL; }

std::string version() { return "0.1.0"; }

namespace {

DependencyInfo probe_eigen() {
  Eigen::Matrix3d a;
  a << 4, 1, 0, 1, 3, 1, 0, 1, 2;
  const double det = a.determinant();  // 4*(6-1) - 1*(2-0) = 18
  std::ostringstream v;
  v << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "." << EIGEN_MINOR_VERSION;
  return {"Eigen", v.str(), std::abs(det - 18.0) < 1e-12, "det([[4,1,0],[1,3,1],[0,1,2]]) = " + std::to_string(det)};
}

DependencyInfo probe_opencv() {
  cv::Mat m = cv::Mat::eye(3, 3, CV_64F) * 2.0;
  const double s = cv::sum(m)[0];
  return {"OpenCV", CV_VERSION, s == 6.0, "sum(2*I3) = " + std::to_string(s)};
}

DependencyInfo probe_octomap() {
  octomap::OcTree tree(0.1);
  tree.updateNode(octomap::point3d(0.05f, 0.05f, 0.05f), true);
  const octomap::OcTreeNode* node = tree.search(0.05, 0.05, 0.05);
  const bool ok = node != nullptr && tree.isNodeOccupied(node);
  return {"OctoMap", HOLOSCENE_OCTOMAP_VERSION, ok, "occupied leaves after one hit = " + std::to_string(tree.getNumLeafNodes())};
}

DependencyInfo probe_apriltag() {
  apriltag_family_t* family = tag36h11_create();
  const int bits = family->nbits;
  const int codes = static_cast<int>(family->ncodes);
  tag36h11_destroy(family);
  return {"AprilTag", "3", bits == 36 && codes == 587,
          "tag36h11: " + std::to_string(bits) + " bits, " + std::to_string(codes) + " codes"};
}

DependencyInfo probe_openmp() {
  return {"OpenMP", std::to_string(_OPENMP), omp_get_max_threads() >= 1,
          "max threads = " + std::to_string(omp_get_max_threads())};
}

}  // namespace

std::vector<DependencyInfo> probe_dependencies() {
#if HOLOSCENE_WITH_PCL
  return {probe_eigen(), probe_opencv(), probe_octomap(), probe_pcl(), probe_apriltag(), probe_openmp()};
#else
  return {probe_eigen(), probe_opencv(), probe_octomap(), probe_apriltag(), probe_openmp()};
#endif
}

}  // namespace holoscene
