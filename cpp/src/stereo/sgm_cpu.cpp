// SGM kernels: which x86 kernels this CPU can run (false in a build without them).
#include "sgm_simd.hpp"

namespace holoscene::stereo::detail {

#if HOLOSCENE_X86_KERNELS
bool cpu_has_avx2() {
  static const bool ok = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi");
  return ok;
}
bool cpu_has_avx512() {
  static const bool ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                         __builtin_cpu_supports("avx512vl");
  return ok;
}
#else
bool cpu_has_avx2() { return false; }
bool cpu_has_avx512() { return false; }
#endif
}  // namespace holoscene::stereo::detail
