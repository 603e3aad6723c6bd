#pragma once
// Internal: the ISA attributes shared by the SGM kernel files (sgm_*.cpp).
// The hot functions are compiled in several ISA variants (target_clones, picked by the loader); the
// hand-written AVX-512/AVX2 kernels carry target attributes and are called only after a CPU check
// (cpu_has_avx512/cpu_has_avx2). No file needs per-file ISA compile flags, so a HOLOSCENE_PORTABLE build
// (HOLOSCENE_X86_KERNELS == 0) compiles every file without any x86 intrinsic.
#include "sgm_kernels.hpp"

#if HOLOSCENE_X86_KERNELS
// GCC 12 warns about its own AVX-512 intrinsic headers (false positive, GCC bug 105593).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#define HOLOSCENE_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "arch=x86-64-v2", "default")))
/// AVX-512 (F, BW, VL) kernels; callable only when cpu_has_avx512().
#define HOLOSCENE_AVX512 __attribute__((target("avx512f,avx512bw,avx512vl,avx2,bmi,bmi2,popcnt")))
/// AVX2 kernels; callable only when cpu_has_avx2().
#define HOLOSCENE_AVX2 __attribute__((target("avx2,bmi,bmi2,popcnt")))
#else
#define HOLOSCENE_CLONES
#endif
#define HOLOSCENE_INLINE inline __attribute__((always_inline))
