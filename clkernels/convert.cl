// Pixel type conversions on the device, shared by every effect whose kernels read float32
// only (gpgpu_fx.image.DeviceImage.astype). PoCL has no cl_khr_fp16: half data moves with
// vload_half / vstore_half, which are core OpenCL, and is never used in arithmetic.
// Each work-item converts a contiguous chunk of values in a loop the vectoriser widens.
#include "common.h"

__kernel void half_to_float(__global const half* restrict src, __global float* restrict dst,
                            int n, int chunk) {
    int s = get_global_id(0) * chunk;
    int e = min(s + chunk, n);
    for (int k = s; k < e; k++) dst[k] = vload_half(k, src);
}

// Round to nearest even, as numpy's astype(float16); out-of-range values become +-inf.
__kernel void float_to_half(__global const float* restrict src, __global half* restrict dst,
                            int n, int chunk) {
    int s = get_global_id(0) * chunk;
    int e = min(s + chunk, n);
    for (int k = s; k < e; k++) vstore_half_rte(src[k], k, dst);
}
