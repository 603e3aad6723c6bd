#pragma once
// Internal: a blocking barrier for the few worker threads of one computation (stereo/sgm.cpp).
#include <atomic>
#include <condition_variable>
#include <mutex>

namespace holoscene::detail {

/// Spin-wait hint: PAUSE on x86, YIELD on ARM.
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__) || defined(__arm__)
  __asm__ __volatile__("yield");
#endif
}

/// Barrier for n (1 or 2) threads: spins for a few microseconds, then blocks (a loaded machine must not
/// burn the waiting thread's time); abandon() releases the waiters for good (the other thread failed).
class Barrier {
 public:
  explicit Barrier(int n) : n_(n) {}
  void wait() {
    if (n_ <= 1) return;
    const unsigned gen = gen_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == n_) {
      arrived_.store(0, std::memory_order_relaxed);
      {
        std::lock_guard<std::mutex> lock(m_);
        gen_.fetch_add(1, std::memory_order_release);
      }
      cv_.notify_all();
      return;
    }
    for (int i = 0; i < 4000; ++i) {
      if (gen_.load(std::memory_order_acquire) != gen || abandoned_.load()) return;
      cpu_relax();
    }
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return gen_.load(std::memory_order_acquire) != gen || abandoned_.load(); });
  }
  void abandon() {
    {
      std::lock_guard<std::mutex> lock(m_);
      abandoned_ = true;
    }
    cv_.notify_all();
  }

 private:
  int n_;
  std::atomic<int> arrived_{0};
  std::atomic<unsigned> gen_{0};
  std::atomic<bool> abandoned_{false};
  std::mutex m_;
  std::condition_variable cv_;
};

}  // namespace holoscene::detail
