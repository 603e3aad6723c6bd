// C++ harness: holoscene SGM (8 paths, defaults) beside OpenCV StereoSGBM_3WAY (blockSize 5), interleaved, one
// process, medians of process CPU time and wall time; prints a hash of the disparity image (NaN-canonical) so that
// two builds can be checked for identical output. Linked against the static library, so perf sees the kernels'
// symbols (the Python extension is stripped). Build after `make dev`:
//   g++ -O2 -std=c++17 -flto=auto -I cpp/include -I /usr/include/opencv4 benchmarks/cpp/sgm_vs_sgbm.cpp \
//     build/dev/libholoscene_core.a -lopencv_calib3d -lopencv_imgcodecs -lopencv_imgproc -lopencv_core -lgomp \
//     -lpthread -o /tmp/sgm_vs_sgbm
// Run: /tmp/sgm_vs_sgbm LEFT.png RIGHT.png D THREADS RUNS [MIN_DISPARITY [PATHS]]
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "holoscene/core/threads.hpp"
#include "holoscene/stereo/sgm.hpp"

namespace {

double cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s LEFT RIGHT D THREADS RUNS [MIN_DISPARITY [PATHS]]\n", argv[0]);
    return 2;
  }
  const cv::Mat l = cv::imread(argv[1], cv::IMREAD_GRAYSCALE), r = cv::imread(argv[2], cv::IMREAD_GRAYSCALE);
  const int D = std::atoi(argv[3]), threads = std::atoi(argv[4]), runs = std::max(1, std::atoi(argv[5]));
  const int dmin = argc > 6 ? std::atoi(argv[6]) : 0;
  if (l.empty() || r.empty() || D <= 0) {
    std::fprintf(stderr, "could not read the images or D <= 0\n");
    return 2;
  }
  holoscene::set_num_threads(threads);
  cv::setNumThreads(threads);
  holoscene::stereo::SGMParams p;
  p.min_disparity = dmin;
  p.max_disparity = dmin + D;
  if (argc > 7) p.paths = std::atoi(argv[7]);
  const holoscene::stereo::SGM sgm(p);
  auto ocv = cv::StereoSGBM::create(dmin, D, 5, 8 * 25, 32 * 25, 1, 63, 10, 100, 2, cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat d = sgm.compute(l, r), od;
  ocv->compute(l, r, od);  // warm-up
  std::vector<double> hw, hc, ow, oc;
  for (int i = 0; i < runs; ++i) {
    double w = wall_seconds(), c = cpu_seconds();
    d = sgm.compute(l, r);
    hw.push_back(wall_seconds() - w), hc.push_back(cpu_seconds() - c);
    w = wall_seconds(), c = cpu_seconds();
    ocv->compute(l, r, od);
    ow.push_back(wall_seconds() - w), oc.push_back(cpu_seconds() - c);
  }
  uint64_t h = 1469598103934665603ull;  // FNV-1a of the disparities, every NaN as one pattern
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const float v = d.at<float>(y, x);
      uint32_t u;
      std::memcpy(&u, &v, 4);
      if (v != v) u = 0x7fc00000u;
      h = (h ^ u) * 1099511628211ull;
    }
  std::printf("%dx%d D %d dmin %d threads %d: CPU ms holoscene %.1f OpenCV %.1f ratio %.2f | wall ms holoscene %.1f "
              "OpenCV %.1f ratio %.2f | hash %016llx\n",
              l.cols, l.rows, D, dmin, threads, median(hc) * 1e3, median(oc) * 1e3, median(hc) / median(oc),
              median(hw) * 1e3, median(ow) * 1e3, median(hw) / median(ow), (unsigned long long)h);
  return 0;
}
