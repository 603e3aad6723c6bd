#pragma once
// Internal (stereo/sgm.cpp): one aggregation pass split between threads by direction. The pass's directions
// are independent recurrences, so each stage thread runs a subset of them over every row in pass order; the
// partial sums of a row (and its matching costs, computed once by stage 0) go from stage to stage through a
// ring of row slots. int16 addition in any order gives the same sums, so results equal the unsplit pass.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

#include "../core/barrier.hpp"

namespace holoscene::stereo::detail {

/// Direction subsets (local bits: 1 horizontal, 2 diagonal, 4 vertical, 8 anti-diagonal) of a pass with the
/// given mask split into `stages` stages (1, 2 or 4); the last stage holds the horizontal direction.
inline std::vector<unsigned> stage_masks(unsigned mask, int stages) {
  if (stages <= 1) return {mask};
  if (mask == 0xFu) return stages >= 4 ? std::vector<unsigned>{0x2u, 0x8u, 0x4u, 0x1u} : std::vector<unsigned>{0xAu, 0x5u};
  if (mask == 0x5u) return {0x4u, 0x1u};
  return {mask};
}

/// Rows finished by each stage of one pass (counted in pass order), with blocking waits: stage j may take row n
/// when stage j - 1 has finished it, and stage 0 may reuse the slot of row n - slots when the last stage has.
class StageProgress {
 public:
  StageProgress(int stages, int slots) : done_(stages), slots_(slots) {
    for (auto& d : done_) d.store(0);
  }
  void wait_turn(int stage, int n) {
    const int last = int(done_.size()) - 1;
    auto ready = [&] {
      if (abandoned_.load()) return true;
      if (stage > 0 && done_[stage - 1].load(std::memory_order_acquire) <= n) return false;
      if (stage == 0 && done_[last].load(std::memory_order_acquire) < n - slots_ + 1) return false;
      return true;
    };
    for (int i = 0; i < 100; ++i) {  // ~5-10 us of PAUSE, then block (a row takes 50-500 us)
      if (ready()) return;
      holoscene::detail::cpu_relax();
    }
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, ready);
  }
  void finish(int stage, int n) {
    {
      std::lock_guard<std::mutex> lock(m_);
      done_[stage].store(n + 1, std::memory_order_release);
    }
    cv_.notify_all();
  }
  void abandon() {
    {
      std::lock_guard<std::mutex> lock(m_);
      abandoned_ = true;
    }
    cv_.notify_all();
  }

 private:
  std::vector<std::atomic<int>> done_;
  int slots_;
  std::atomic<bool> abandoned_{false};
  std::mutex m_;
  std::condition_variable cv_;
};

}  // namespace holoscene::stereo::detail
