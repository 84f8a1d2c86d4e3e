#pragma once
// Loops written for the auto-vectoriser (the search grid's passes, loop_grid.cpp; a controller's
// output_transfer_on_axis): with GCC on x86-64 a function marked RECEPTUNE_SIMD_CLONES is also
// compiled for AVX2 and picked at load time. Its file is compiled with -ffp-contract=off, so both
// versions give the same bits (no fused multiply-add in either; the "avx2" target does not enable
// FMA). Internal header.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__ELF__)
#define RECEPTUNE_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define RECEPTUNE_SIMD_CLONES
#endif
// Helpers of such loops, inlined into each clone.
#if defined(__GNUC__)
#define RECEPTUNE_INLINE inline __attribute__((always_inline))
#define RECEPTUNE_LAMBDA_INLINE __attribute__((always_inline))
#else
#define RECEPTUNE_INLINE inline
#define RECEPTUNE_LAMBDA_INLINE
#endif
