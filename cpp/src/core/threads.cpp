#include "holoscene/core/threads.hpp"

#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

namespace holoscene {
namespace {
std::atomic<int> g_threads{0};  // 0 = not set yet: all hardware threads
}

int hardware_threads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

void set_num_threads(int n) {
  // Unchecked counts reached cv::setNumThreads: 70000 made TBB crash at exit, -5 silently meant all cores.
  if (n < 0 || n > kMaxThreads)
    throw std::invalid_argument("n must be in [0, " + std::to_string(kMaxThreads) + "] (0: all cores), got " +
                                std::to_string(n));
  const int resolved = n <= 0 ? hardware_threads() : n;
  g_threads.store(resolved);
  cv::setNumThreads(resolved);
}

int get_num_threads() {
  const int n = g_threads.load();
  return n <= 0 ? hardware_threads() : n;
}

}  // namespace holoscene
