#pragma once
// Four doubles as one GCC vector, the lane type of the simulation kernels (simulation.cpp,
// modal_simulation.cpp). Internal header.
//
// Lane-wise IEEE arithmetic: the AVX2 clone of a kernel and its baseline (SSE2, two halves) give
// the same bits; no fused multiply-add in either (the "avx2" target does not enable FMA). A sum
// over many terms is kept as four partial sums, one per lane, combined as (l0 + l1) + (l2 + l3)
// (hsum): the same order for any vector width.
//
// GCC builds an AVX2 clone of each kernel; clang (the fuzz and sanitizer builds) supports neither
// target_clones on templates nor __builtin_shuffle: there the one plain version and
// __builtin_shufflevector (the same lanes of the concatenated pair).

namespace receptune::detail {

using V4 = double __attribute__((vector_size(32)));
using V4i = long long __attribute__((vector_size(32)));

/// (v0 + v1) + (v2 + v3).
inline double hsum(const V4& v) { return (v[0] + v[1]) + (v[2] + v[3]); }

}  // namespace receptune::detail

#if defined(__clang__)
#define RECEPTUNE_KERNEL_CLONES
#define RECEPTUNE_SHUFFLE(a, b, i0, i1, i2, i3) __builtin_shufflevector(a, b, i0, i1, i2, i3)
#else
#define RECEPTUNE_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#define RECEPTUNE_SHUFFLE(a, b, i0, i1, i2, i3) __builtin_shuffle(a, b, receptune::detail::V4i{i0, i1, i2, i3})
#endif
