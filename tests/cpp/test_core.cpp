#include <gtest/gtest.h>

#include "holoscene/core/build_info.hpp"
#include "holoscene/core/threads.hpp"

TEST(Core, EveryDependencyIsLinkedAndAnswers) {
  const auto deps = holoscene::probe_dependencies();
  std::vector<std::string> names;
  for (const auto& d : deps) {
    names.push_back(d.name);
    EXPECT_TRUE(d.call_ok) << d.name << ": " << d.detail;
    EXPECT_FALSE(d.version.empty()) << d.name;
  }
  for (const char* wanted : {"Eigen", "OpenCV", "OctoMap", "AprilTag"})
    EXPECT_NE(std::find(names.begin(), names.end(), wanted), names.end()) << wanted;
  // PCL is linked exactly when the build says so (HOLOSCENE_WITH_PCL).
  EXPECT_EQ(std::find(names.begin(), names.end(), "PCL") != names.end(), holoscene::with_pcl());
}

TEST(Core, ThreadCountIsSettable) {
  holoscene::set_num_threads(1);
  EXPECT_EQ(holoscene::get_num_threads(), 1);
  holoscene::set_num_threads(0);
  EXPECT_EQ(holoscene::get_num_threads(), holoscene::hardware_threads());
}
