#pragma once
// Internal: whether the hand-written NEON (aarch64 Advanced SIMD) kernels are compiled in.
// Advanced SIMD is part of the aarch64 baseline, so there is no run-time check. HOLOSCENE_NO_NEON leaves
// them out (the scalar reference build of benchmarks/cpp, and a way to test the portable code on ARM).
// Every NEON kernel uses the same IEEE operations in the same order as the portable code it replaces
// (no fused multiply-add; the core is compiled with -ffp-contract=off), so results are bit-identical.
#if defined(__aarch64__) && defined(__ARM_NEON) && !defined(HOLOSCENE_NO_NEON)
#define HOLOSCENE_NEON 1
#include <arm_neon.h>
#else
#define HOLOSCENE_NEON 0
#endif
