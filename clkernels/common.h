// Shared helpers for all gpgpu_fx kernels.
#ifndef GFX_COMMON_H
#define GFX_COMMON_H

// PoCL's sqrt() is a library call the loop vectoriser cannot widen; the clang builtin
// lowers to llvm.sqrt, which it can (docs/pocl.md). The host passes -DGFX_POCL only when
// building for PoCL.
#ifdef GFX_POCL
#define gfx_sqrt(x) __builtin_sqrtf(x)
#else
#define gfx_sqrt(x) sqrt(x)
#endif

// Library calls and helpers PoCL's inliner leaves as calls stop the loop vectoriser;
// force small helpers inline there.
#ifdef GFX_POCL
#define GFX_INLINE inline __attribute__((always_inline))
#else
#define GFX_INLINE inline
#endif

// Chris Wellons' lowbias32 integer hash: counter-based randomness for seeded, work-group
// independent results (cellular feature points, moving-noise coin tosses). The host has
// the same function in numpy uint32 arithmetic.
GFX_INLINE uint gfx_hash32(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

// -- PoCL builtin wrappers of the noise and cellular kernels ---------------------------
// floor, fabs and fma are library calls on PoCL, and a call stops the loop vectoriser; the
// clang builtins lower to LLVM intrinsics, which it widens (docs/pocl.md).
#ifdef GFX_POCL
#define gfx_floorf(x) __builtin_floorf(x)
#define gfx_fabsf(x) __builtin_fabsf(x)
#define gfx_fmaf(a, b, c) __builtin_fmaf(a, b, c)
#else
#define gfx_floorf(x) floor(x)
#define gfx_fabsf(x) fabs(x)
#define gfx_fmaf(a, b, c) fma(a, b, c)
#endif
// -- end of the noise and cellular wrappers ---------------------------------------------

// Every kernel gets its true sizes as arguments; the host pads global sizes up to the
// local size, so work-items past the end must return.
#define GFX_GUARD(i, n) if ((i) >= (n)) return

#endif
