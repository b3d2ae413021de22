// Screen-space ambient occlusion after J. M. Mendez, "A Simple and Practical Approach to
// SSAO" (GameDev.net, 2010). Per pixel p with normal n, every sample q contributes
//     max(0, dot(n, v) - bias) * 1 / (1 + d)          v = normalize(q - p)
// with d = |q - p| * scale (here in units of the sampling radius, so the defaults do not
// depend on the scene's scale); the mean times intensity is the occlusion.
// Sample pattern (the article's): base vectors reflected by a vector from a tiled 64x64
// random-normal texture, the same vector rotated 45 degrees, at 0.25/0.5/0.75/1.0 of the
// screen radius; the back-face variant adds 0.375/0.625/0.875/1.125 on the back buffer.
// SLICE = 1 (estimator="slice", an addition) reads the same samples as the two sides of
// GTAO slices instead (see slice_cos / SIDE below).
//
// Layout (packed by ssao_prep): the kernel gathers one float per sample, the view depth
// z (0 = background), and rebuilds the view-space position from the pinhole model,
// p = z ((x + 0.5 - cx) / fx, (y + 0.5 - cy) / fy, 1). That is 4 bytes per gather instead
// of a 16-byte position (measured at 1920x1080, 16 samples: main 191 -> 130 ms). Normals
// are read from the caller's buffer and rotated per pixel (packing them cost 15 ms a
// frame). World-space P/N are brought to view space by a rigid transform the host fits
// from the buffer itself.
// Kernels run on 2D work-groups of a fixed size (tiles keep gathers cache-local); the
// true image size comes as arguments and padded work-items return.
#include "common.h"

#define RAND_SIZE 64
#define MAX_ITER 8

// PoCL does not inline its builtins (dot, fmin, clamp, rsqrt are calls), and a call or a
// vector-typed value in a kernel keeps its work-item loop scalar; the hot kernels are
// therefore written in scalar arithmetic with clang builtins on PoCL (as gfx_sqrt).
// Measured 1920x1080 x 16 samples: ~1100 ms with builtins, ~130 ms without.
#ifdef GFX_POCL
#define S_FLOOR(x) __builtin_floorf(x)
#define S_FMAX(a, b) __builtin_fmaxf(a, b)
#define S_FMIN(a, b) __builtin_fminf(a, b)
#define S_INLINE inline __attribute__((always_inline))
#define S_FABS(x) __builtin_fabsf(x)
#else
#define S_FLOOR(x) floor(x)
#define S_FMAX(a, b) fmax(a, b)
#define S_FMIN(a, b) fmin(a, b)
#define S_INLINE inline
#define S_FABS(x) fabs(x)
#endif
#define S_CLAMPI(v, lo, hi) ((v) < (lo) ? (lo) : ((v) > (hi) ? (hi) : (v)))

// NaN fails every comparison, so !(z > 0) catches it; inf and beyond far too.
#define S_BACKGROUND(z, far) (!((z) > 0.0f) || !((z) <= (far)))

// The view depth of one pixel, z (0 for background): from the depth buffer (world-space
// P/N) or from P transformed to view space; xf = 12 floats, rotation rows (9) and
// translation (3) from the input's space to view space (identity for view-space input).
// `step` = 2 takes the top-left pixel of every 2x2 block (half-resolution input).
// Normals stay in the caller's buffer; ssao_main rotates and normalises its own.
__kernel void ssao_prep(__global const float* restrict pos, __global const float* restrict depth,
                        int has_depth, int pch, int sw, int sh, int w, int h, int step,
                        float far, __constant float* xf, __global float* restrict zout) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int sx = x * step, sy = y * step;
    sx = sx < sw ? sx : sw - 1;
    sy = sy < sh ? sy : sh - 1;
    int s = sy * sw + sx;
    float z;
    int bg;
    if (has_depth) {
        z = depth[s];
        bg = S_BACKGROUND(z, far);
    } else {
        float P0 = pos[s * pch], P1 = pos[s * pch + 1], P2 = pos[s * pch + 2];
        z = xf[6] * P0 + xf[7] * P1 + xf[8] * P2 + xf[11];
        bg = S_BACKGROUND(z, far) || !((P0 - P0) == 0.0f) || !((P1 - P1) == 0.0f);  // inf, NaN
    }
    zout[y * w + x] = bg ? 0.0f : z;
}

// -- the camera fit on the device ------------------------------------------------------
// A DeviceImage G-buffer is fitted where it lives, so ssao() downloads no pixels (a
// blocking read would stall the queue of a pipeline). The same fits as the host's
// (gpgpu_fx.effects.ssao.fit_camera), in float, in two reductions each followed by one
// work-item that solves, writing the camera buffer `cam` (CAM_N floats):
//   [0..8] rotation rows, [9..11] translation (input space -> view space),
//   [12..15] fx fy cx cy, [16..19] the same for the half-resolution level,
//   [20] largest foreground depth (LOD's far), [21] status: 1 = fit usable; 0 too few
//   foreground pixels, -1 no variation across the image, -2 X/Z (Y/Z) falls with the
//   column (row): not a +z camera, -3 no focal length from world P and depth (ssao_main
//   writes AO 1, open, everywhere unless 1; the host turns the code into a message).
// Partial sums are per work-item over a strided subset of pixels (FIT_ITEMS items; the
// host sizes the stride for ~20000 pixels, as the host fit). Positions are summed
// relative to an item's first valid point and merged with Chan et al.'s pairwise
// update, so float keeps the digits of far-away scenes.
#define FIT_ITEMS 256
#define FIT_P1 12
#define FIT_P2 16
#define FIT_PAIRS 64

inline uint fit_hash(uint x) {  // PCG output function (O'Neill), as aotrace.cl
    x = x * 747796405u + 2891336453u;
    uint v = ((x >> ((x >> 28u) + 4u)) ^ x) * 277803737u;
    return (v >> 22u) ^ v;
}

// has_depth = 0 (view-space P): focal fit sums, per axis X/Z against the centred column:
//   [0] n [1] sum t [2] sum c [3] sum t^2 [4] sum t c  (x), [5..8] the same for y.
// has_depth = 1 (world-space P + planar depth), when f is unknown (want_pairs): random
// pixel pairs, [9] sum num den, [10] sum den^2 (see focal_from_world_positions).
// [11]: largest foreground depth. Values are relative to the first valid sample of
// the item (t0, c0), so the solve merges centred sums.
__kernel void ssao_fit_sums(__global const float* restrict pos, int pch,
                            __global const float* restrict depth, int has_depth, int want_pairs,
                            int w, int h, int stride, int full_max, float far,
                            __global float* restrict part) {
    int g = get_global_id(0);
    if (g >= FIT_ITEMS) return;
    float acc[FIT_P1];
    for (int k = 0; k < FIT_P1; k++) acc[k] = 0.0f;
    // full_max: LOD's far is the largest depth of every pixel (the host fit's value), not
    // of the subset
    for (int y = g; full_max && y < h; y += FIT_ITEMS) {
        for (int x = 0; x < w; x++) {
            int s = y * w + x;
            float z = has_depth ? depth[s] : pos[s * pch + 2];
            acc[11] = S_BACKGROUND(z, far) ? acc[11] : S_FMAX(acc[11], z);
        }
    }
    float o[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    int have = 0;
    for (int y = g * stride; y < h; y += FIT_ITEMS * stride) {
        for (int x = 0; x < w; x += stride) {
            int s = y * w + x;
            float P0 = pos[s * pch], P1 = pos[s * pch + 1], P2 = pos[s * pch + 2];
            float z = has_depth ? depth[s] : P2;
            int ok = !S_BACKGROUND(z, far) && (P0 - P0) == 0.0f && (P1 - P1) == 0.0f
                     && (P2 - P2) == 0.0f;
            if (!ok) continue;
            acc[11] = S_FMAX(acc[11], z);  // (the subset's, unless full_max)
            if (has_depth) continue;
            float t = P0 / P2, c = (float)x + 0.5f - 0.5f * (float)w;
            float u = P1 / P2, r = (float)y + 0.5f - 0.5f * (float)h;
            if (!have) { o[0] = t; o[1] = c; o[2] = u; o[3] = r; have = 1; }
            t -= o[0]; c -= o[1]; u -= o[2]; r -= o[3];
            acc[0] += 1.0f;
            acc[1] += t; acc[2] += c; acc[3] += t * t; acc[4] += t * c;
            acc[5] += u; acc[6] += r; acc[7] += u * u; acc[8] += u * r;
        }
    }
    if (has_depth && want_pairs) {
        int npix = w * h;
        for (int k = 0; k < FIT_PAIRS; k++) {
            uint hk = fit_hash((uint)(g * FIT_PAIRS + k) * 2u + 0x3C6Eu);
            int a = (int)(hk % (uint)npix), b = (int)(fit_hash(hk ^ 0xB5297A4Du) % (uint)npix);
            float za = depth[a], zb = depth[b];
            float A0 = pos[a * pch], A1 = pos[a * pch + 1], A2 = pos[a * pch + 2];
            float B0 = pos[b * pch], B1 = pos[b * pch + 1], B2 = pos[b * pch + 2];
            int ok = !S_BACKGROUND(za, far) && !S_BACKGROUND(zb, far)
                     && (A0 - A0 + A1 - A1 + A2 - A2) == 0.0f && (B0 - B0 + B1 - B1 + B2 - B2) == 0.0f;
            if (!ok) continue;
            float e0 = A0 - B0, e1 = A1 - B1, e2 = A2 - B2, dz = za - zb;
            float num = e0 * e0 + e1 * e1 + e2 * e2 - dz * dz;
            float du = za * ((float)(a % w) + 0.5f - 0.5f * (float)w)
                     - zb * ((float)(b % w) + 0.5f - 0.5f * (float)w);
            float dv = za * ((float)(a / w) + 0.5f - 0.5f * (float)h)
                     - zb * ((float)(b / w) + 0.5f - 0.5f * (float)h);
            float den = du * du + dv * dv;
            acc[9] += num * den;
            acc[10] += den * den;
        }
    }
    // back to absolute first moments: sum t = sum (t - t0) + n t0, and the centred second
    // moments stay as they are (merged by the solve about the item's own mean)
    float n = acc[0];
    __global float* q = part + g * FIT_P1;
    float mt = n > 0.0f ? acc[1] / n : 0.0f, mc = n > 0.0f ? acc[2] / n : 0.0f;
    float mu = n > 0.0f ? acc[5] / n : 0.0f, mr = n > 0.0f ? acc[6] / n : 0.0f;
    q[0] = n;
    q[1] = mt + o[0]; q[2] = mc + o[1];
    q[3] = acc[3] - n * mt * mt; q[4] = acc[4] - n * mt * mc;        // centred sums
    q[5] = mu + o[2]; q[6] = mr + o[3];
    q[7] = acc[7] - n * mu * mu; q[8] = acc[8] - n * mu * mr;
    q[9] = acc[9]; q[10] = acc[10]; q[11] = acc[11];
}

// Merge item means/centred sums (Chan, Golub, LeVeque's pairwise update) and solve the
// intrinsics. f_given > 0: focal length known (fov_y). One work-item.
__kernel void ssao_fit_solve(__global const float* restrict part, int has_depth, float f_given,
                             int w, int h, __global float* restrict cam) {
    if (get_global_id(0) != 0) return;
    float n = 0.0f, mt = 0.0f, mc = 0.0f, stt = 0.0f, stc = 0.0f;
    float mu = 0.0f, mr = 0.0f, suu = 0.0f, sur = 0.0f, snd = 0.0f, sdd = 0.0f, zmax = 0.0f;
    for (int g = 0; g < FIT_ITEMS; g++) {
        __global const float* q = part + g * FIT_P1;
        snd += q[9]; sdd += q[10]; zmax = S_FMAX(zmax, q[11]);
        float ni = q[0];
        if (!(ni > 0.0f)) continue;
        float nn = n + ni, k = n * ni / nn;
        float dt = q[1] - mt, dc = q[2] - mc, du = q[5] - mu, dr = q[6] - mr;
        stt += q[3] + k * dt * dt; stc += q[4] + k * dt * dc;
        suu += q[7] + k * du * du; sur += q[8] + k * du * dr;
        mt += dt * ni / nn; mc += dc * ni / nn; mu += du * ni / nn; mr += dr * ni / nn;
        n = nn;
    }
    int ok = 1;
    float fx, fy, cx, cy;
    if (f_given > 0.0f || has_depth) {
        float inv_f2 = sdd > 0.0f ? snd / sdd : 0.0f;
        fx = f_given > 0.0f ? f_given : (inv_f2 > 0.0f ? rsqrt(inv_f2) : 1.0f);
        ok = (f_given > 0.0f || inv_f2 > 0.0f) ? 1 : -3;
        ok = (has_depth && !(zmax > 0.0f)) ? 0 : ok;
        fy = fx; cx = 0.5f * (float)w; cy = 0.5f * (float)h;
    } else {
        // col + 0.5 = fx X/Z + cx: the least-squares slope and intercept per axis
        fx = stt > 0.0f ? stc / stt : 0.0f;
        fy = suu > 0.0f ? sur / suu : 0.0f;
        cx = 0.5f * (float)w + mc - fx * mt;
        cy = 0.5f * (float)h + mr - fy * mu;
        ok = !(n >= 8.0f) ? 0 : (!(stt > 1e-18f * n) || !(suu > 1e-18f * n)) ? -1
             : (!(fx > 0.0f) || !(fy > 0.0f)) ? -2 : 1;
        fx = ok == 1 ? fx : 1.0f; fy = ok == 1 ? fy : 1.0f;
    }
    for (int k = 0; k < 12; k++) cam[k] = (k == 0 || k == 4 || k == 8) ? 1.0f : 0.0f;
    cam[12] = fx; cam[13] = fy; cam[14] = cx; cam[15] = cy;
    // low-res pixel i sits on full-res pixel 2i (Camera.half)
    cam[16] = 0.5f * fx; cam[17] = 0.5f * fy; cam[18] = 0.5f * cx + 0.25f; cam[19] = 0.5f * cy + 0.25f;
    cam[20] = zmax > 0.0f ? zmax : 1.0f;
    cam[21] = (float)ok;
}

// World-space P + depth, second pass: sums for the rigid fit between P and the view
// points the depth implies (pinhole from cam[12..15]): per item n, mean P (3), mean V (3),
// centred cross sums sum (P - mP)(V - mV)^T (9, row-major).
__kernel void ssao_fit_rigid_sums(__global const float* restrict pos, int pch,
                                  __global const float* restrict depth, int w, int h, int stride,
                                  float far, __constant float* cam, __global float* restrict part) {
    int g = get_global_id(0);
    if (g >= FIT_ITEMS) return;
    float ifx = 1.0f / cam[12], ify = 1.0f / cam[13], cx = cam[14], cy = cam[15];
    float n = 0.0f, sp[3] = {0.0f, 0.0f, 0.0f}, sv[3] = {0.0f, 0.0f, 0.0f}, c[9];
    float op[3] = {0.0f, 0.0f, 0.0f}, ov[3] = {0.0f, 0.0f, 0.0f};
    for (int k = 0; k < 9; k++) c[k] = 0.0f;
    for (int y = g * stride; y < h; y += FIT_ITEMS * stride) {
        for (int x = 0; x < w; x += stride) {
            int s = y * w + x;
            float z = depth[s];
            float P[3] = {pos[s * pch], pos[s * pch + 1], pos[s * pch + 2]};
            if (S_BACKGROUND(z, far) || !((P[0] - P[0] + P[1] - P[1] + P[2] - P[2]) == 0.0f)) continue;
            float V[3] = {z * (((float)x + 0.5f - cx) * ifx), z * (((float)y + 0.5f - cy) * ify), z};
            if (n == 0.0f) {
                for (int a = 0; a < 3; a++) { op[a] = P[a]; ov[a] = V[a]; }
            }
            n += 1.0f;
            for (int a = 0; a < 3; a++) {
                float pa = P[a] - op[a];
                sp[a] += pa;
                sv[a] += V[a] - ov[a];
                for (int b = 0; b < 3; b++) c[3 * a + b] += pa * (V[b] - ov[b]);
            }
        }
    }
    __global float* q = part + g * FIT_P2;
    q[0] = n;
    for (int a = 0; a < 3; a++) {
        float mp = n > 0.0f ? sp[a] / n : 0.0f;
        q[1 + a] = mp + op[a];
        q[4 + a] = (n > 0.0f ? sv[a] / n : 0.0f) + ov[a];
        for (int b = 0; b < 3; b++) {
            float mv = n > 0.0f ? sv[b] / n : 0.0f;
            q[7 + 3 * a + b] = c[3 * a + b] - n * mp * mv;
        }
    }
}

// Merge the rigid-fit sums and solve the rotation by Horn's quaternion method ("Closed-
// form solution of absolute orientation using unit quaternions", JOSA A 4(4), 1987): the
// unit quaternion is the eigenvector of the largest eigenvalue of a symmetric 4x4 matrix
// of the cross sums (cyclic Jacobi here). It needs no SVD and always gives a rotation
// (never a reflection), planar point sets included. One work-item.
__kernel void ssao_fit_rigid_solve(__global const float* restrict part, __global float* restrict cam) {
    if (get_global_id(0) != 0) return;
    float n = 0.0f, mp[3] = {0.0f, 0.0f, 0.0f}, mv[3] = {0.0f, 0.0f, 0.0f}, S[9];
    for (int k = 0; k < 9; k++) S[k] = 0.0f;
    for (int g = 0; g < FIT_ITEMS; g++) {
        __global const float* q = part + g * FIT_P2;
        float ni = q[0];
        if (!(ni > 0.0f)) continue;
        float nn = n + ni, k = n * ni / nn;
        float dp[3], dv[3];
        for (int a = 0; a < 3; a++) { dp[a] = q[1 + a] - mp[a]; dv[a] = q[4 + a] - mv[a]; }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) S[3 * a + b] += q[7 + 3 * a + b] + k * dp[a] * dv[b];
        for (int a = 0; a < 3; a++) { mp[a] += dp[a] * ni / nn; mv[a] += dv[a] * ni / nn; }
        n = nn;
    }
    float sxx = S[0], sxy = S[1], sxz = S[2], syx = S[3], syy = S[4], syz = S[5];
    float szx = S[6], szy = S[7], szz = S[8];
    float A[16] = {sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,
                   syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,
                   szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,
                   sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz};
    float V[16];
    for (int k = 0; k < 16; k++) V[k] = (k % 5 == 0) ? 1.0f : 0.0f;
    for (int sweep = 0; sweep < 12; sweep++) {
        for (int p = 0; p < 3; p++) {
            for (int r = p + 1; r < 4; r++) {
                float apq = A[4 * p + r];
                if (fabs(apq) < 1e-30f) continue;
                float theta = (A[4 * r + r] - A[4 * p + p]) / (2.0f * apq);
                float t = (theta >= 0.0f ? 1.0f : -1.0f) / (fabs(theta) + sqrt(theta * theta + 1.0f));
                float cs = rsqrt(t * t + 1.0f), sn = t * cs;
                for (int k = 0; k < 4; k++) {  // A = J^T A J, columns then rows
                    float akp = A[4 * k + p], akr = A[4 * k + r];
                    A[4 * k + p] = cs * akp - sn * akr;
                    A[4 * k + r] = sn * akp + cs * akr;
                }
                for (int k = 0; k < 4; k++) {
                    float apk = A[4 * p + k], ark = A[4 * r + k];
                    A[4 * p + k] = cs * apk - sn * ark;
                    A[4 * r + k] = sn * apk + cs * ark;
                }
                for (int k = 0; k < 4; k++) {
                    float vkp = V[4 * k + p], vkr = V[4 * k + r];
                    V[4 * k + p] = cs * vkp - sn * vkr;
                    V[4 * k + r] = sn * vkp + cs * vkr;
                }
            }
        }
    }
    int best = 0;
    for (int k = 1; k < 4; k++) best = A[5 * k] > A[5 * best] ? k : best;
    float q0 = V[best], qx = V[4 + best], qy = V[8 + best], qz = V[12 + best];
    float qn = rsqrt(q0 * q0 + qx * qx + qy * qy + qz * qz);
    q0 *= qn; qx *= qn; qy *= qn; qz *= qn;
    float R[9] = {1.0f - 2.0f * (qy * qy + qz * qz), 2.0f * (qx * qy - q0 * qz), 2.0f * (qx * qz + q0 * qy),
                  2.0f * (qx * qy + q0 * qz), 1.0f - 2.0f * (qx * qx + qz * qz), 2.0f * (qy * qz - q0 * qx),
                  2.0f * (qx * qz - q0 * qy), 2.0f * (qy * qz + q0 * qx), 1.0f - 2.0f * (qx * qx + qy * qy)};
    for (int k = 0; k < 9; k++) cam[k] = R[k];
    for (int a = 0; a < 3; a++)
        cam[9 + a] = mv[a] - (R[3 * a] * mp[0] + R[3 * a + 1] * mp[1] + R[3 * a + 2] * mp[2]);
    cam[21] = n >= 4.0f ? cam[21] : 0.0f;
}

// Depth levels (McGuire, Mara, Luebke, "Scalable Ambient Obscurance", HPG 2012): the
// samples of a pixel with a large screen radius read a decimated copy of the depth, so
// its gathers stay in cache (1920x1080, radius ~200 px: ssao_main about 2x faster).
// Level L (one buffer; offsets in `lvl`) holds full-res pixel (2^L x, 2^L y)
// at (x, y). A pixel whose outermost sample offset r is at least 2^(MIP_Q + L) pixels
// reads level L for all its samples: each snaps to the nearest point of the 2^L grid,
// at most r / 2^(MIP_Q + 1) away (1/64 of the outermost offset, 1/16 of the innermost
// with MIP_Q = 5), and its position is rebuilt at that pixel's exact coordinates, so it
// is still a true surface point. Under 2^(MIP_Q + 1) pixels every sample reads level 0,
// the article's nearest pixel. Unlike SAO the levels are decimated, not filtered: a
// gather never sees a depth that is not in the image. One level per pixel, not per
// radius: four isomorphic level computations get packed by the SLP pass, which keeps
// PoCL's work-item loop scalar.
#ifndef MIP_Q
#define MIP_Q 5
#endif
// floor(log2 r) - MIP_Q from the float's exponent (r >= 0, finite), clamped to [0, nlev]
// (a sum of threshold compares is packed into a vector reduction: scalar again)
S_INLINE int mip_level(float r, int nlev) {
    int e = ((as_int(r) >> 23) & 0xFF) - 127 - MIP_Q;
    return e < 0 ? 0 : (e > nlev ? nlev : e);
}
// The level record: the buffer offset picked by selects among values loaded once (a
// per-lane index into the table is a gather, and an == chain becomes a switch: either
// keeps the loop scalar); its size ceil(w / 2^L) x ceil(h / 2^L) (depth_levels), grid
// step 2^L and its inverse made from the float exponent (no division; the width,
// height and step picked by selects as well cost ~8% of ssao_main).
#define LV_PICK(L, a) ((L) >= 6 ? a##6 : (L) >= 5 ? a##5 : (L) >= 4 ? a##4 : (L) >= 3 ? a##3 \
                       : (L) >= 2 ? a##2 : (L) >= 1 ? a##1 : a##0)
#define LV_LOAD(k) int lvo##k = lvl[k];
#define LEVEL_VARS(r)                                                                     \
    int L = mip_level((r) * rmax, nlev);                                                  \
    int lo = LV_PICK(L, lvo), lw = (w + (1 << L) - 1) >> L, lh = (h + (1 << L) - 1) >> L; \
    float ls = as_float((127 + L) << 23), li = as_float((127 - L) << 23);

// The sample point q of pixel (px, py) at offset (ox, oy), for ao_term and slice_cos:
// the nearest point of the depth level's grid, kept in float (exact for any image size)
// to spare int<->float conversions, the int copy only indexing (level 0: ls = li = 1,
// the nearest pixel); its depth qz, whether it is on screen, and q - p = (d0, d1, dz)
// with q = qz (uq, vq, 1), p = z (up, vp, 1), as (qz - z) uq + z (uq - up): the
// difference of two far, nearly equal positions loses every digit otherwise. (A macro:
// an inline function with out-parameters is one more thing PoCL's vectoriser may refuse.)
#define SAMPLE_POINT                                                                      \
    float gx = S_FLOOR(((float)px + ox) * li + 0.5f), gy = S_FLOOR(((float)py + oy) * li + 0.5f); \
    int qx = (int)gx, qy = (int)gy;                                                       \
    int inside = qx >= 0 && qx < lw && qy >= 0 && qy < lh;                                \
    float qz = zb[off + S_CLAMPI(qy, 0, lh - 1) * lw + S_CLAMPI(qx, 0, lw - 1)];          \
    float fqx = gx * ls, fqy = gy * ls;                                                   \
    float dz = qz - p2;                                                                   \
    float d0 = dz * ((fqx + 0.5f - cx) * ifx) + p2 * ((fqx - (float)px) * ifx);           \
    float d1 = dz * ((fqy + 0.5f - cy) * ify) + p2 * ((fqy - (float)py) * ify);

// One sample: the article's doAmbientOcclusion without intensity (applied once at the
// end), with max(0, dot(n, v) - bias) / (1 + d) folded into one division. Occluders
// beyond sqrt(range2) are ignored (an addition to the article: the ray-traced AO it is
// calibrated to caps rays at the radius; range2 = 3e38 turns it off). Off-screen and
// background samples hold no occluder and add nothing, so borders and sky never darken
// a pixel. cam = (1/fx, 1/fy, cx, cy); (off, lw, lh, ls, li): the depth level read.
S_INLINE float ao_term(__global const float* restrict zb, int px, int py, float ox, float oy,
                       float ifx, float ify, float cx, float cy,
                       float p0, float p1, float p2, float n0, float n1, float n2,
                       float bias, float scale, float range2, float fa, float fb,
                       int off, int lw, int lh, float ls, float li) {
    SAMPLE_POINT
    float d2 = dz;
    float l2 = d0 * d0 + d1 * d1 + d2 * d2;
    float len = gfx_sqrt(l2);
    // (dot(n, diff) / len - bias) / (1 + len * scale), the sign test on the numerator
    float num = n0 * d0 + n1 * d1 + n2 * d2 - bias * len;
    // window in the occluder distance (the ray-traced AO this approximates caps its rays):
    // 1 up to the ramp, linear in the squared distance to 0 at the cutoff (fa - l2 fb
    // clamped to [0, 1]; fa = 1, fb = 0: none), and nothing from the cutoff on
    float win = S_FMIN(S_FMAX(fa - l2 * fb, 0.0f), 1.0f);
    float t = num * win / (len + l2 * scale);
    return (inside && qz > 0.0f && num > 0.0f && l2 < range2) ? t : 0.0f;
}

// -- SLICE = 1: the slice estimator ------------------------------------------------------
// Instead of summing the article's per-sample term, each pattern direction is one side of
// a slice through the view vector (Jimenez et al., "Practical Real-Time Strategies for
// Accurate Indirect Occlusion", SIGGRAPH 2016 course: GTAO; as in Intel's XeGTAO): the
// side's samples give the horizon, the largest cosine to the view vector V of q - p
// (each lowered towards the tangent line's by the distance window: cutoff, falloff;
// occluders past the ray length hide nothing), and the cosine-weighted visible arc from
// the horizon to the tangent line is integrated in closed form. With n the angle of the
// normal projected into the slice (length L) and h the horizon angle, both from V, GTAO's
// arc
//     L (cos n + 2 h sin n - cos(2 h - n)) / 4
// is, in cos h = c, 0.5 (nv (1 - c^2) + ls F(c)), nv = n.V, ls = L sin n and
// F(c) = acos c - c sqrt(1 - c^2) (no angle needed). Occlusion = 1 - the sum of the arcs
// over the sum of the open arcs (c at the tangent line): with few slices the open sum of
// a tilted normal is not exactly 1, and a plane must stay open. The article's parameters
// keep their roles: bias, the elevation sine a sample needs to occlude; scale, its
// 1 / (1 + d scale) attenuation (of the horizon's rise, see slice_cos); intensity.
// F in arithmetic: (1 - |c|)^1.5 times a cubic least-squares fit (|error| < 5e-5;
// F(-c) = pi - F(c)); acos is a scalar library call on PoCL.
S_INLINE float s_arcf(float c) {
    float a = S_FABS(c), u = 1.0f - a;
    float r = u * gfx_sqrt(u) * (1.5708461f + a * (0.355134f + a * (-0.04943463f + 0.00911253f * a)));
    return c < 0.0f ? 3.14159265f - r : r;
}

// The horizon candidate of one sample: the cosine to V of q - p moved into the slice
// plane along the tangent plane (pixel rounding puts q off the plane; moving it along
// t = a - n (n.a), a the slice axis, keeps a point of the pixel's own tangent plane on
// the tangent line, so a plane stays open), lowered towards `low` (the tangent line's)
// by the distance window; `low` when q holds no occluder (off screen, background) or
// when rounding took it more than 60 degrees out of the plane or to the slice's other
// side (e, o, ev = e.V, on = n.o: see SIDE). d'' = d - t k, k = (d.a) / (t.a),
// t.a = |a|^2 - (n.a)^2 = 1 / irq2: d''.V = d.V + (n.V)(n.a) k,
// |d''|^2 = |d|^2 - k (d.a - 2 (n.d)(n.a)).
S_INLINE float slice_cos(__global const float* restrict zb, int px, int py, float ox, float oy,
                         float ifx, float ify, float cx, float cy,
                         float p2, float n0, float n1, float n2, float v0, float v1, float v2,
                         float a0, float a1, float a2, float na, float nv, float irq2, float low,
                         float e0, float e1, float ev, float on,
                         float bias, float sc, float range2, float fa, float fb,
                         int off, int lw, int lh, float ls, float li) {
    SAMPLE_POINT
    float l2 = d0 * d0 + d1 * d1 + dz * dz;
    float da = d0 * a0 + d1 * a1 + dz * a2, dn = d0 * n0 + d1 * n1 + dz * n2;
    float k = da * irq2;
    float m2 = l2 - k * (da - 2.0f * dn * na);
    float dv = d0 * v0 + d1 * v1 + dz * v2 + nv * na * k;  // d''.V
    float sm = gfx_sqrt(m2);
    // d''.o, o = e - (e.V) V the side's direction: t.o = -(n.a)(n.o), n.o = on
    float side = d0 * e0 + d1 * e1 - ev * (dv - nv * na * k) + k * na * on;
    float win = S_FMIN(S_FMAX(fa - l2 * fb, 0.0f), 1.0f);
    // a sample rounded far out of the plane or past V (sub-pixel radii) says nothing
    // about this side; nor one within the article's bias of the tangent plane (n.d'' =
    // n.d: the sine of its elevation is dn / sm, the article's n.v)
    int ok = inside && qz > 0.0f && m2 > 0.25f * l2 && side > 0.0f && l2 < range2
             && dn > bias * sm;
    // the cosine c = dv / sm, raised above `low` by the window times the article's
    // 1 / (1 + d scale), d = sm (one division for both)
    return ok ? low + (dv - low * sm) * win / (sm + m2 * sc) : low;
}

// The slice through V and the offset (ox, oy) of the full radius, its radii k1, k2 (and
// kb1, kb2 on the back-face buffer when BACK): adds the arc of its side towards the offset
// to ao and its open arc to op, and, when `both`, the same for the opposite side (offset
// -(ox, oy): the same slice, so its set-up is this one negated; see PAIRED).
// e = (ox / fx, oy / fy, 0) is the offset's view-space direction; the slice plane is
// spanned by V and e, its axis a = e x V (|a|^2 = |e|^2 - (e.V)^2); the projected normal
// has L^2 = 1 - (n.a)^2 / |a|^2, L cos n = n.V and L sin n = n.(e - (e.V) V) / |a|.
#define SLICE_COS(buf, g, k) slice_cos(buf, x, y, (g) * sox * (k), (g) * soy * (k), ifx, ify, cx, cy, \
                                       p2, n0, n1, n2, v0, v1, v2, (g) * sa0, (g) * sa1, (g) * sa2, \
                                       (g) * sna, nv, srq * srq, -(g) * ssn, (g) * se0, (g) * se1,  \
                                       (g) * sev, (g) * son, bias, sc, range2, fa, fb,             \
                                       lo, lw, lh, ls, li)
// fo: F(-g sin n) for the open arc (F(c) = pi - F(-c): one s_arcf serves both sides)
#define SIDE_ARC(g, fo, k1, k2, kb1, kb2) {                                               \
        float shc = S_FMAX(SLICE_COS(zb, g, k1), SLICE_COS(zb, g, k2));                   \
        if (BACK) shc = S_FMAX(shc, S_FMAX(SLICE_COS(back, g, kb1), SLICE_COS(back, g, kb2))); \
        float gsn = (g) * ssn, gls = (g) * sls;                                           \
        shc = S_FMIN(S_FMAX(shc, -gsn), 1.0f);                                            \
        ao += 0.5f * (nv * (1.0f - shc * shc) + gls * s_arcf(shc));                       \
        op += 0.5f * (nv * (1.0f - gsn * gsn) + gls * (fo));                              \
    }
#define SLICE_SIDES(ox, oy, k1, k2, kb1, kb2, both) {                                     \
        float sox = (ox), soy = (oy);                                                     \
        float se0 = sox * ifx, se1 = soy * ify;                                           \
        float sev = se0 * v0 + se1 * v1;                                                  \
        float saa = se0 * se0 + se1 * se1 - sev * sev;                                    \
        float sa0 = se1 * v2, sa1 = -se0 * v2, sa2 = se0 * v1 - se1 * v0;                 \
        float sna = n0 * sa0 + n1 * sa1 + n2 * sa2;                                       \
        float son = se0 * n0 + se1 * n1 - sev * nv;                                       \
        float sra = gfx_sqrt(saa), srq = 1.0f / gfx_sqrt(S_FMAX(saa - sna * sna, 1e-30f)); \
        float ssn = S_FMIN(S_FMAX(son * srq, -1.0f), 1.0f);     /* sin n */               \
        float sls = son / sra;                                  /* L sin n */             \
        float sfo = s_arcf(-ssn);                                                         \
        SIDE_ARC(1.0f, sfo, k1, k2, kb1, kb2)                                             \
        if (both) SIDE_ARC(-1.0f, 3.14159265f - sfo, k1, k2, kb1, kb2)                    \
    }

// ITER (iterations = samples / 4, 1..8) and BACK (back-face buffer) are build options:
// a fully unrolled, uniform sample loop leaves the work-item loop innermost, which is
// what PoCL/LLVM vectorise. LOD (per-pixel iterations) masks the unrolled iterations
// past the pixel's count (a real skip on GPUs; SIMD lanes on a CPU run them anyway).
#ifndef ITER
#define ITER 4
#endif
#ifndef BACK
#define BACK 0
#endif
#ifndef SLICE
#define SLICE 0
#endif
#ifndef TANGENT
#define TANGENT 0
#endif
#ifndef LODK
#define LODK 0
#define ITER_BASE ITER
#endif
// PAIRED (SLICE, even ITER; base_directions makes iteration j + 1 the exact opposite
// of iteration j, j even): both are the two sides of the same slices and share their
// set-up; iteration j + 1 adds nothing of its own. The same output; ssao_main 0.82-0.89x
// the time of unpaired sides (1920x1080, 16 samples, PoCL; benchmarks/ssao_build_ab.py
// -- -DPAIRED=0 "").
#ifndef PAIRED
#define PAIRED 0
#endif

#define TERM(buf, ux, uy, k) ao_term(buf, x, y, (ux) * (k), (uy) * (k), ifx, ify, cx, cy,     \
                                         p0, p1, p2, n0, n1, n2, bias, sc, range2, fa, fb,    \
                                         lo, lw, lh, ls, li)
#if SLICE
#define ACCUMULATE(j)                                                                     \
        SLICE_SIDES(ax, ay, rk0, rk2, rb0, rb2, PAIRED && (!LODK || it > (j) + 1))        \
        SLICE_SIDES(ex, ey, rk1, rk3, rb1, rb3, PAIRED && (!LODK || it > (j) + 1))
#else
#define ACCUMULATE(j)                                                                     \
        ao += TERM(zb, ax, ay, rk0) + TERM(zb, ex, ey, rk1)                             \
            + TERM(zb, ax, ay, rk2) + TERM(zb, ex, ey, rk3);                            \
        if (BACK) {                                                                       \
            ao += TERM(back, ax, ay, rb0) + TERM(back, ex, ey, rb1)                       \
                + TERM(back, ax, ay, rb2) + TERM(back, ex, ey, rb3);                      \
        }
#endif
#define ITERATION(j)                                                                      \
    if (ITER > (j) && (!LODK || it > (j)) && !(PAIRED && ((j) & 1))) {                    \
        float bx = dirs[2 * (j)], by = dirs[2 * (j) + 1];                                 \
        float dd = 2.0f * (bx * r0 + by * r1);                                            \
        float ax = bx - dd * r0, ay = by - dd * r1;          /* reflect(vec[j], rand) */  \
        float ex = ax * rc - ay * rs, ey = ax * rs + ay * rc;  /* turned by half a step */ \
        float sx = MAPX(ax, ay), sy = MAPY(ax, ay);  /* to pixels */                      \
        float tx = MAPX(ex, ey), ty = MAPY(ex, ey);                                       \
        ax = sx; ay = sy; ex = tx; ey = ty;                                               \
        ACCUMULATE(j)                                                                     \
    }

// dirs: ITER unit base vectors evenly spaced (360 / ITER degrees; the article's 4 at 16
// samples) and (rc, rs) = the turn of the partner set, half the spacing (the article's
// 45 degrees), so every sample count covers 2 ITER evenly spaced directions.
// radius in world units; scale and the window (fa, fb) per world unit.
// xf: the camera buffer (layout above ssao_fit_sums): transform, intrinsics of level
// nstep (1 = full, 2 = half resolution), LOD far (when far_lod <= 0) and the fit status.
__kernel void ssao_main(__global const float* restrict zb, __global const float* restrict nrm,
                        int nch, int nsw, int nstep, __constant float* xf,
                        __global const float* restrict back,
                        __global const float* restrict rnd, __constant float* dirs,
                        int w, int h, float radius, float max_px,
                        float intensity, float scale, float bias, float range2,
                        float rc, float rs, float fa, float fb,
                        float contrast,
                        float far_lod, __constant int* lvl, int nlev,
                        __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
    int ci = nstep == 1 ? 12 : 16;
    float fx = xf[ci], fy = xf[ci + 1], cx = xf[ci + 2], cy = xf[ci + 3];
    float far = far_lod > 0.0f ? far_lod : xf[20];
    float ifx = 1.0f / fx, ify = 1.0f / fy;
    float z = zb[i];
    float p0 = z * (((float)x + 0.5f - cx) * ifx), p1 = z * (((float)y + 0.5f - cy) * ify), p2 = z;
    // the pixel's normal from the caller's buffer (nch channels, rows nsw wide, every
    // nstep-th pixel), rotated to view space and normalised
    int ns = nch * (y * nstep * nsw + x * nstep);
    float N0 = nrm[ns], N1 = nrm[ns + 1], N2 = nrm[ns + 2];
    float n0 = xf[0] * N0 + xf[1] * N1 + xf[2] * N2;
    float n1 = xf[3] * N0 + xf[4] * N1 + xf[5] * N2;
    float n2 = xf[6] * N0 + xf[7] * N1 + xf[8] * N2;
    float nn = n0 * n0 + n1 * n1 + n2 * n2;
    int ri = 2 * ((y & (RAND_SIZE - 1)) * RAND_SIZE + (x & (RAND_SIZE - 1)));
    float r0 = rnd[ri], r1 = rnd[ri + 1];
    // background, or no usable normal: early out, AO 1 = open (a real skip on GPUs)
    if (!(z > 0.0f) || !(nn > 1e-12f) || !(nn < 1e30f) || !(xf[21] > 0.0f)) {
        out[i] = 1.0f;
        return;
    }
    float ninv = 1.0f / gfx_sqrt(nn);
    n0 *= ninv;
    n1 *= ninv;
    n2 *= ninv;
    // radius / p.z, clamped so a pixel at z -> 0 samples a bounded screen footprint
    float zinv = 1.0f / z;
    float radx = S_FMIN(radius * fx * zinv, max_px), rady = S_FMIN(radius * fy * zinv, max_px);
#if SLICE
    float pli = 1.0f / gfx_sqrt(p0 * p0 + p1 * p1 + p2 * p2);
    float v0 = -p0 * pli, v1 = -p1 * pli, v2 = -p2 * pli;  // the view vector, towards the eye
    float nv = S_FMAX(n0 * v0 + n1 * v1 + n2 * v2, 0.0f);
    float op = 0.0f;  // the open arcs
#endif
    // The pattern's unit 2D directions to pixel offsets, a 2x2 matrix per pixel.
    // TANGENT = 0, the article: a disk on the screen, radius / z pixels.
    // TANGENT = 1: a disk of that radius on the pixel's tangent plane (orthonormal basis
    // t1, t2 around n: Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017),
    // projected by the Jacobian of the pinhole projection at p, d(x/z) = (dx - u dz) / z;
    // the screen disk is foreshortened on surfaces seen at an angle, the tangent disk
    // samples the same world neighbourhood at every view angle.
    // (TANGENT is a build option: a run-time branch here keeps PoCL's work-item loop
    // scalar, and computing both costs every pixel)
#if TANGENT
    float sg = n2 >= 0.0f ? 1.0f : -1.0f;
    float ta = -1.0f / (sg + n2);
    float tb = n0 * n1 * ta;
    float t1x = 1.0f + sg * n0 * n0 * ta, t1y = sg * tb, t1z = -sg * n0;
    float t2x = tb, t2y = sg + n1 * n1 * ta, t2z = -n1;
    float pu = p0 * zinv, pv = p1 * zinv;
    float m00 = radx * (t1x - t1z * pu), m01 = radx * (t2x - t2z * pu);
    float m10 = rady * (t1y - t1z * pv), m11 = rady * (t2y - t2z * pv);
#define MAPX(ux, uy) (m00 * (ux) + m01 * (uy))
#define MAPY(ux, uy) (m10 * (ux) + m11 * (uy))
    float rmax = S_FMAX(S_FABS(m00) + S_FABS(m01), S_FABS(m10) + S_FABS(m11));
#else
    float rmax = S_FMAX(radx, rady);
#define MAPX(ux, uy) (radx * (ux))
#define MAPY(ux, uy) (rady * (uy))
#endif
    float sc = scale / radius;
    // the pattern's radii (fractions of the radius) after the directions in dirs: the
    // article's 0.25 0.5 0.75 1 (back faces 0.375 .. 1.125), or those to a power
    float rk0 = dirs[2 * ITER], rk1 = dirs[2 * ITER + 1], rk2 = dirs[2 * ITER + 2], rk3 = dirs[2 * ITER + 3];
    float rb0 = dirs[2 * ITER + 4], rb1 = dirs[2 * ITER + 5], rb2 = dirs[2 * ITER + 6], rb3 = dirs[2 * ITER + 7];
    LV_LOAD(0) LV_LOAD(1) LV_LOAD(2) LV_LOAD(3) LV_LOAD(4) LV_LOAD(5) LV_LOAD(6)
    LEVEL_VARS(BACK ? rb3 : rk3)  // the outermost offset picks the level
    int it = ITER;
#if LODK
    // the article's lerp(6, 2, z / far) around 4 iterations, scaled to ITER_BASE
    float tz = S_FMIN(S_FMAX(z / far, 0.0f), 1.0f);
    it = (int)((1.5f - tz) * (float)ITER_BASE);
    it = S_CLAMPI(it, 1, ITER);
#endif
    float ao = 0.0f;
    ITERATION(0) ITERATION(1) ITERATION(2) ITERATION(3)
    ITERATION(4) ITERATION(5) ITERATION(6) ITERATION(7)
#if SLICE
    // occlusion 1 - visibility, visibility = the arcs over the open arcs
    float v = S_FMIN(S_FMAX((op > 0.0f ? 1.0f - ao / op : 0.0f) * intensity, 0.0f), 1.0f);
#else
    float v = S_FMIN(ao * intensity / (float)(it * (BACK ? 8 : 4)), 1.0f);
#endif
    // contrast: v + k v (1 - v), monotone on [0, 1] for |k| <= 1; the role of the final
    // power of HBAO+ (PowerExponent) and XeGTAO (FinalValuePower), 1 - (1 - v)^p ~ the
    // same with k = p - 1, without a pow() call (a scalar libm call on PoCL). Written out
    // as AO, 1 = open (the convention of Cycles', Arnold's and RenderMan's AO passes).
    out[i] = 1.0f - (v + contrast * v * (1.0f - v));
}

// Depth-aware weight: Epanechnikov in the relative depth difference, 1 - t^2 with
// t = (zq - zp) / (sigma zp) = (zq - zp) kz, kz = 1 / (sigma zp) once per pixel
// (arithmetic only: exp() is a scalar call on PoCL); background (zq = 0) has weight 0.
S_INLINE float depth_weight(float zq, float zp, float kz) {
    float t = (zq - zp) * kz;
    float wt = 1.0f - t * t;
    return (zq > 0.0f && wt > 0.0f) ? wt : 0.0f;
}

// One pass of a separable depth-aware bilateral blur, horizontal (ssao_blur_h) or
// vertical (ssao_blur_v): spatial weight 1 - (k / (BLUR_R + 1))^2 times depth_weight;
// background neither receives nor gives. BLUR_R (the radius) is a build option so the
// tap loop unrolls. One pixel per work-item stayed scalar on PoCL ("instruction return
// type cannot be vectorized": the unrolled taps get SLP-packed first; ~20 ms a pass at
// 1920x1080, radius 2).
#ifndef BLUR_R
#define BLUR_R 2
#endif
// Each work-item walks a run of `chunk` pixels of one row (the layout PoCL vectorises:
// the pixel loop is the innermost loop once the taps are unrolled).
#define BLUR_KERNEL(name, TAP)                                                            \
__kernel void name(__global const float* restrict src, __global const float* restrict zb,  \
                   int w, int h, int chunk, float inv_sz, __global float* restrict dst) { \
    int y = get_global_id(1), x0 = get_global_id(0) * chunk;                              \
    if (y >= h || x0 >= w) return;                                                        \
    int x1 = x0 + chunk < w ? x0 + chunk : w;                                             \
    for (int x = x0; x < x1; x++) {                                                       \
        int i = y * w + x;                                                                \
        float zp = zb[i];                                                                 \
        float kz = inv_sz / zp;                                                           \
        float sum = 0.0f, wsum = 0.0f;                                                    \
        _Pragma("unroll")                                                                 \
        for (int k = -BLUR_R; k <= BLUR_R; k++) {                                         \
            int q = TAP;                                                                  \
            float kr = (float)k * (1.0f / (float)(BLUR_R + 1));                           \
            float wt = (1.0f - kr * kr) * depth_weight(zb[q], zp, kz);                    \
            sum += wt * src[q];                                                           \
            wsum += wt;                                                                   \
        }                                                                                 \
        dst[i] = (zp > 0.0f) ? sum / wsum : 1.0f; /* wsum >= 1 on foreground */          \
    }                                                                                     \
}
BLUR_KERNEL(ssao_blur_h, y * w + S_CLAMPI(x + k, 0, w - 1))
BLUR_KERNEL(ssao_blur_v, S_CLAMPI(y + k, 0, h - 1) * w + x)

// Depth-aware upsampling of half-resolution AO: bilinear weights of the 4 nearest low-res
// pixels (low-res pixel (i, j) sits on full-res pixel (2i, 2j)) times depth_weight; when
// no neighbour has a similar depth, the one closest in depth is taken.
__kernel void ssao_upsample(__global const float* restrict lo, __global const float* restrict lz,
                            int lw, int lh, __global const float* restrict zb, int w, int h,
                            float inv_sz, __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
    float zp = zb[i];
    float kz = inv_sz / zp;
    int x0 = x >> 1, y0 = y >> 1;
    int x1 = x0 + 1 < lw ? x0 + 1 : lw - 1, y1 = y0 + 1 < lh ? y0 + 1 : lh - 1;
    float fxw = (x & 1) ? 0.5f : 0.0f, fyw = (y & 1) ? 0.5f : 0.0f;
    int q00 = y0 * lw + x0, q10 = y0 * lw + x1, q01 = y1 * lw + x0, q11 = y1 * lw + x1;
    float w00 = (1.0f - fxw) * (1.0f - fyw) * depth_weight(lz[q00], zp, kz);
    float w10 = fxw * (1.0f - fyw) * depth_weight(lz[q10], zp, kz);
    float w01 = (1.0f - fxw) * fyw * depth_weight(lz[q01], zp, kz);
    float w11 = fxw * fyw * depth_weight(lz[q11], zp, kz);
    float wsum = w00 + w10 + w01 + w11;
    float sum = w00 * lo[q00] + w10 * lo[q10] + w01 * lo[q01] + w11 * lo[q11];
    // fallback: the neighbour nearest in depth (background neighbours never chosen)
    float d00 = lz[q00] > 0.0f ? S_FABS(lz[q00] - zp) : INFINITY;
    float d10 = lz[q10] > 0.0f ? S_FABS(lz[q10] - zp) : INFINITY;
    float d01 = lz[q01] > 0.0f ? S_FABS(lz[q01] - zp) : INFINITY;
    float d11 = lz[q11] > 0.0f ? S_FABS(lz[q11] - zp) : INFINITY;
    float best = lo[q00], bd = d00;
    best = d10 < bd ? lo[q10] : best; bd = d10 < bd ? d10 : bd;
    best = d01 < bd ? lo[q01] : best; bd = d01 < bd ? d01 : bd;
    best = d11 < bd ? lo[q11] : best;
    float v = (wsum > 1e-4f) ? sum / wsum : best;
    out[i] = (zp > 0.0f) ? v : 1.0f;
}

// Every k-th pixel of every k-th row of a ch-channel float image, from element src_off
// of src (rows sw wide) to element dst_off of dst: the depth levels (level L = every
// 2^L-th pixel of level 0, all levels in one buffer, so src and dst may be the same
// buffer at disjoint offsets) and quality="auto"'s small copy of the G-buffer.
__kernel void ssao_decimate(__global const float* src, int src_off, int ch, int sw, int w, int h,
                            int k, __global float* dst, int dst_off) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int s = src_off + (y * k * sw + x * k) * ch, d = dst_off + (y * w + x) * ch;
    for (int c = 0; c < ch; c++) dst[d + c] = src[s + c];
}

// The article's composite, colour (ambient) times AO (1 = open, as a renderer's AO
// pass is multiplied); channels past RGB (alpha) are kept. One work-item per pixel of
// a ch-channel float image.
__kernel void composite_ao(__global const float* restrict color, __global const float* restrict ao,
                           int n, int ch, __global float* restrict out) {
    int i = get_global_id(0);
    if (i >= n) return;
    float k = ao[i];
    for (int c = 0; c < ch; c++) {
        float v = color[i * ch + c];
        out[i * ch + c] = (c < 3) ? v * k : v;
    }
}

// View-space positions from a depth channel (camera at the origin looking down +z, x
// right, y down). planar: depth is z; radial: depth is the distance along the pixel ray.
// Background depth (0, inf, NaN) passes through as z so ssao() still sees it.
__kernel void position_from_depth(__global const float* restrict depth, int w, int h,
                                  float fx, float fy, float cx, float cy, int radial, float sign,
                                  __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
    float d = depth[i] * sign;
    float u = ((float)x + 0.5f - cx) / fx, v = ((float)y + 0.5f - cy) / fy;
    float z = radial ? d * rsqrt(u * u + v * v + 1.0f) : d;
    int ok = isfinite(z) && z > 0.0f;
    out[i * 3] = ok ? u * z : 0.0f;
    out[i * 3 + 1] = ok ? v * z : 0.0f;
    out[i * 3 + 2] = z;
}

// Normals from view-space positions: cross product of the one-sided differences (left or
// right, up or down) with the smaller depth change, so depth edges do not bend normals;
// oriented towards the camera. Background gets (0, 0, 0).
__kernel void normals_from_position(__global const float* restrict pos, int pch, int w, int h,
                                    __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
#define LDP(k) ((float3)(pos[(k) * pch], pos[(k) * pch + 1], pos[(k) * pch + 2]))
    float3 p = LDP(i);
    float3 n = (float3)(0.0f);
    if (p.z > 0.0f && isfinite(p.z)) {
        float3 l = LDP(y * w + max(x - 1, 0)), r = LDP(y * w + min(x + 1, w - 1));
        float3 u = LDP(max(y - 1, 0) * w + x), d = LDP(min(y + 1, h - 1) * w + x);
        int lok = x > 0 && l.z > 0.0f && isfinite(l.z), rok = x < w - 1 && r.z > 0.0f && isfinite(r.z);
        int uok = y > 0 && u.z > 0.0f && isfinite(u.z), dok = y < h - 1 && d.z > 0.0f && isfinite(d.z);
        int use_r = rok && (!lok || fabs(r.z - p.z) <= fabs(p.z - l.z));
        int use_d = dok && (!uok || fabs(d.z - p.z) <= fabs(p.z - u.z));
        float3 ddx = use_r ? r - p : p - l;
        float3 ddy = use_d ? d - p : p - u;
        float3 c = cross(ddx, ddy);
        float cl = dot(c, c);
        if ((lok || rok) && (uok || dok) && cl > 0.0f) {
            c *= rsqrt(cl);
            n = dot(c, p) > 0.0f ? -c : c;  // face the camera at the origin
        }
    }
#undef LDP
    out[i * 3] = n.x;
    out[i * 3 + 1] = n.y;
    out[i * 3 + 2] = n.z;
}
