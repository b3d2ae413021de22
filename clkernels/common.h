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

// ---- SSAO's wrappers (scalar S_*, 8-wide V8_*) -----------------------------------------
// Scalar: clang builtins on PoCL (they lower to LLVM intrinsics), OpenCL built-ins
// elsewhere (docs/pocl.md#library-calls).
#ifdef GFX_POCL
#define S_FLOOR(x) __builtin_floorf(x)
#define S_FMAX(a, b) __builtin_fmaxf(a, b)
#define S_FMIN(a, b) __builtin_fminf(a, b)
#define S_FABS(x) __builtin_fabsf(x)
#else
#define S_FLOOR(x) floor(x)
#define S_FMAX(a, b) fmax(a, b)
#define S_FMIN(a, b) fmin(a, b)
#define S_FABS(x) fabs(x)
#endif
#define S_INLINE GFX_INLINE
#define S_CLAMPI(v, lo, hi) ((v) < (lo) ? (lo) : ((v) > (hi) ? (hi) : (v)))

// 8-wide: kernels that compute eight pixels per work-item in float8 / int8 arithmetic
// (docs/pocl.md#explicit-vectors). On PoCL the OpenCL vector built-ins are calls into its
// library, so these name the LLVM intrinsics themselves (an asm label on a declaration
// makes clang emit the intrinsic); elsewhere they are the OpenCL built-ins. Minimum and
// maximum are selects, which lower to vector instructions on every target.
#ifdef GFX_POCL
float8 __attribute__((overloadable)) gfx_v8_sqrt(float8 x) __asm("llvm.sqrt.v8f32");
float8 __attribute__((overloadable)) gfx_v8_floor(float8 x) __asm("llvm.floor.v8f32");
float8 __attribute__((overloadable)) gfx_v8_fabs(float8 x) __asm("llvm.fabs.v8f32");
uint8 __attribute__((overloadable)) gfx_v8_popcount(uint8 x) __asm("llvm.ctpop.v8i32");
#define V8_SQRT(x) gfx_v8_sqrt(x)
#define V8_FLOOR(x) gfx_v8_floor(x)
#define V8_FABS(x) gfx_v8_fabs(x)
#define V8_POPCOUNT(x) gfx_v8_popcount(x)
#else
#define V8_SQRT(x) sqrt(x)
#define V8_FLOOR(x) floor(x)
#define V8_FABS(x) fabs(x)
#define V8_POPCOUNT(x) popcount(x)
#endif
#define V8_MIN(a, b) ((a) < (b) ? (a) : (b))
#define V8_MAX(a, b) ((a) > (b) ? (a) : (b))
#define V8_CLAMP(v, lo, hi) V8_MIN(V8_MAX(v, lo), hi)
// eight floats of the __global float buffer `buf` at the int8 indices `ix`: the AVX2
// gather instruction where the target has it (its intrinsic, named as above), else one
// load per lane
#if defined(GFX_POCL) && defined(__AVX2__)
float8 __attribute__((overloadable)) gfx_v8_gather(float8 src, const __global char* base, int8 ix,
                                                   float8 mask, char scale)
    __asm("llvm.x86.avx2.gather.d.ps.256");
#define V8_GATHER(buf, ix) gfx_v8_gather((float8)(0.0f), (const __global char*)(buf), (ix), \
                                         as_float8((int8)(-1)), 4)
#else
#define V8_GATHER(buf, ix) ((float8)((buf)[(ix).s0], (buf)[(ix).s1], (buf)[(ix).s2], (buf)[(ix).s3], \
                                     (buf)[(ix).s4], (buf)[(ix).s5], (buf)[(ix).s6], (buf)[(ix).s7]))
#endif
// the same gather with lanes off (m = 0) not read and 0 there, so the indices of those
// lanes need no clamping
#if defined(GFX_POCL) && defined(__AVX2__)
#define V8_GATHER_IF(buf, ix, m) gfx_v8_gather((float8)(0.0f), (const __global char*)(buf), (ix), \
                                               as_float8(m), 4)
#else
#define V8_GATHER_IF1_(buf, ix, m, c) ((m).c ? (buf)[(ix).c] : 0.0f)
#define V8_GATHER_IF(buf, ix, m) ((float8)(V8_GATHER_IF1_(buf, ix, m, s0), V8_GATHER_IF1_(buf, ix, m, s1), \
        V8_GATHER_IF1_(buf, ix, m, s2), V8_GATHER_IF1_(buf, ix, m, s3), V8_GATHER_IF1_(buf, ix, m, s4), \
        V8_GATHER_IF1_(buf, ix, m, s5), V8_GATHER_IF1_(buf, ix, m, s6), V8_GATHER_IF1_(buf, ix, m, s7)))
#endif
// int8 lane numbers 0..7
#define V8_LANES ((int8)(0, 1, 2, 3, 4, 5, 6, 7))
// the largest of eight floats
#define V8_HMAX(v) S_FMAX(S_FMAX(S_FMAX((v).s0, (v).s1), S_FMAX((v).s2, (v).s3)), \
                          S_FMAX(S_FMAX((v).s4, (v).s5), S_FMAX((v).s6, (v).s7)))

// Width-generic lanes for ssao_main: VL (a -D option, 8 or 16) pixels per work-item in
// vf / vi / vu; the host picks 16 where the device's native float vector is 16 wide
// (AVX-512), else 8 (docs/pocl.md#explicit-vectors). VN_* are the V8_* above at that
// width; a 16-wide gather is two 8-wide ones (the AVX-512 gather intrinsics take a mask
// type OpenCL C cannot name).
#ifdef VL
#if VL == 16
typedef float16 vf;
typedef int16 vi;
typedef uint16 vu;
#define CONVERT_VF convert_float16
#define CONVERT_VI convert_int16
#define AS_VF as_float16
#define AS_VU as_uint16
#define VN_LANES ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define VN_HALVES(a, b) ((int16)((int8)(a), (int8)(b)))
#define VN_GATHER(buf, ix) ((float16)(V8_GATHER(buf, (ix).lo), V8_GATHER(buf, (ix).hi)))
#define VN_GATHER_IF(buf, ix, m) ((float16)(V8_GATHER_IF(buf, (ix).lo, (m).lo), \
                                            V8_GATHER_IF(buf, (ix).hi, (m).hi)))
#ifdef GFX_POCL
float16 __attribute__((overloadable)) gfx_v16_sqrt(float16 x) __asm("llvm.sqrt.v16f32");
float16 __attribute__((overloadable)) gfx_v16_floor(float16 x) __asm("llvm.floor.v16f32");
float16 __attribute__((overloadable)) gfx_v16_fabs(float16 x) __asm("llvm.fabs.v16f32");
float16 __attribute__((overloadable)) gfx_v16_rint(float16 x) __asm("llvm.rint.v16f32");
uint16 __attribute__((overloadable)) gfx_v16_popcount(uint16 x) __asm("llvm.ctpop.v16i32");
#define VN_SQRT(x) gfx_v16_sqrt(x)
#define VN_FLOOR(x) gfx_v16_floor(x)
#define VN_FABS(x) gfx_v16_fabs(x)
#define VN_RINT(x) gfx_v16_rint(x)
#define VN_POPCOUNT(x) gfx_v16_popcount(x)
#endif
#else
typedef float8 vf;
typedef int8 vi;
typedef uint8 vu;
#define CONVERT_VF convert_float8
#define CONVERT_VI convert_int8
#define AS_VF as_float8
#define AS_VU as_uint8
#define VN_LANES V8_LANES
#define VN_HALVES(a, b) ((int8)(a))
#define VN_GATHER(buf, ix) V8_GATHER(buf, ix)
#define VN_GATHER_IF(buf, ix, m) V8_GATHER_IF(buf, ix, m)
#ifdef GFX_POCL
float8 __attribute__((overloadable)) gfx_v8_rint(float8 x) __asm("llvm.rint.v8f32");
#define VN_SQRT(x) V8_SQRT(x)
#define VN_FLOOR(x) V8_FLOOR(x)
#define VN_FABS(x) V8_FABS(x)
#define VN_RINT(x) gfx_v8_rint(x)
#define VN_POPCOUNT(x) V8_POPCOUNT(x)
#endif
#endif
// VL consecutive floats from p, at any alignment, and the store of vf v there: an
// under-aligned vector type on PoCL (vloadn / vstoren are library calls there), vloadn /
// vstoren elsewhere
#ifdef GFX_POCL
typedef float gfx_vf_unaligned __attribute__((ext_vector_type(VL), aligned(4)));
#define VN_LOADU(p) ((vf)(*(const __global gfx_vf_unaligned*)(p)))
#define VN_STOREU(p, v) (*(__global gfx_vf_unaligned*)(p) = (v))
#elif VL == 16
#define VN_LOADU(p) vload16(0, p)
#define VN_STOREU(p, v) vstore16(v, 0, p)
#else
#define VN_LOADU(p) vload8(0, p)
#define VN_STOREU(p, v) vstore8(v, 0, p)
#endif
#ifndef GFX_POCL
#define VN_SQRT(x) sqrt(x)
#define VN_FLOOR(x) floor(x)
#define VN_FABS(x) fabs(x)
#define VN_RINT(x) rint(x)
#define VN_POPCOUNT(x) popcount(x)
#endif
#endif

// ---- end of SSAO's wrappers ------------------------------------------------------------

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
