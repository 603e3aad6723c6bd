// The only translation unit of the core foundation that includes PCL (its headers compile slowly).
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/pcl_config.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "holoscene/core/build_info.hpp"

namespace holoscene {

DependencyInfo probe_pcl() {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 10; ++i) cloud->push_back(pcl::PointXYZ(static_cast<float>(i), 0.f, 0.f));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  std::vector<int> index(1);
  std::vector<float> sq_dist(1);
  tree.nearestKSearch(pcl::PointXYZ(6.8f, 0.1f, 0.f), 1, index, sq_dist);
  return {"PCL", PCL_VERSION_PRETTY, index[0] == 7, "nearest of (6.8, 0.1, 0) among x = 0..9 is index " + std::to_string(index[0])};
}

}  // namespace holoscene
