#pragma once
// Internal: parallel loops over the thread count chosen by holoscene::set_num_threads.
#include <omp.h>

#include "holoscene/core/threads.hpp"

namespace holoscene::detail {

/// Calls body(i) for i in [begin, end) on get_num_threads() threads (dynamic schedule).
/// Loops shorter than `serial_below` iterations run on the calling thread: waking a team costs
/// microseconds on an idle machine and milliseconds on a loaded one, more than a small loop's work.
template <class Body>
void parallel_for(int begin, int end, Body&& body, int chunk = 1, int serial_below = 2) {
  const int threads = get_num_threads();
  if (threads <= 1 || end - begin < serial_below || end - begin <= chunk) {
    for (int i = begin; i < end; ++i) body(i);
    return;
  }
#pragma omp parallel for num_threads(threads) schedule(dynamic, chunk)
  for (int i = begin; i < end; ++i) body(i);
}

}  // namespace holoscene::detail
