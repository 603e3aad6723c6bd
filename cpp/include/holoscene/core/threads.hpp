#pragma once
/// @file threads.hpp
/// Process-wide thread count used by every parallel holoscene kernel (and OpenCV calls inside them).

namespace holoscene {

/// Largest thread count set_num_threads accepts.
constexpr int kMaxThreads = 1024;

/// Sets the number of threads for holoscene kernels; 0 means "all hardware threads". Throws
/// std::invalid_argument for n < 0 or n > kMaxThreads.
void set_num_threads(int n);

/// Returns the number of threads holoscene kernels will use (at least 1).
int get_num_threads();

/// Number of hardware threads of this machine (at least 1).
int hardware_threads();

}  // namespace holoscene
