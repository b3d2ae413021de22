// Screen-space ambient occlusion: horizon slices with a visibility bitmask and an estimated
// occluder thickness.
//
// Per pixel p (view space, normal n, view vector V towards the eye) one slice through V in
// a screen direction drawn from interleaved gradient noise (Jimenez, "Next Generation Post
// Processing in Call of Duty: Advanced Warfare", SIGGRAPH 2014); the slice has two sides,
// each marched in STEPS steps out to the screen radius (the ray length at p's depth).
// As in GTAO (Jimenez et al., "Practical Real-Time Strategies for Accurate Indirect
// Occlusion", SIGGRAPH 2016) a direction of a side at cosine c to V carries the
// cosine-weighted weight of the hemisphere there, and the weight from c = 1 down to c is
//     W(c) = (nv (1 - c^2) + ls F(c)) / 2,   F(c) = acos c - c sqrt(1 - c^2),
// nv = n.V, ls = the projected normal's length times the sine of its angle to V on this
// side; W at the tangent line is the side's open weight. Unlike GTAO's single horizon,
// each sample q is an occluder of a thickness T behind the visible surface (a slab from q
// to q + T along the view ray, the model of screen-space ray marching): it hides the
// directions between the front point's cosine and the back point's. Those intervals are
// united in a bitmask of SECTORS equal-weight sectors per side (Therrien et al., "Screen
// Space Indirect Lighting with Visibility Bitmask", 2023, with sectors in W instead of
// angle), so AO = the sum of (1 - set sectors / SECTORS) times the side's open weight over
// the open weights. T comes from the occluder's curvature (ssao_thickness: the chord of
// its osculating circle along the view ray, clamped) or from the back-face buffer (the
// exact thickness). Consecutive points of a side (the pixel, then its samples) whose
// screen midpoint lies on the line between them are linked into one surface, which also
// hides the directions between them (sparse steps leave them open otherwise).
//
// Layout (ssao_prep): one float2 per pixel, (view depth z, 0 = background; thickness T);
// positions are rebuilt from the pinhole model p = z ((x + 0.5 - cx) / fx, (y + 0.5 - cy)
// / fy, 1), so a sample gathers 8 bytes (docs/pocl.md#gathers). The camera record and the
// parameter record are small constant buffers (ssao_camera.h, ssao_records.h).
//
// ssao_main computes eight pixels of a row per work-item in float8 / int8 arithmetic, or
// sixteen in float16 / int16 where the device's native vector is that wide
// (docs/pocl.md#explicit-vectors), so its speed does not depend on whether LLVM's loop
// vectoriser takes the work-item loop on the host CPU model. The others are light
// per-pixel kernels. Kernels run on 2D work-groups of a fixed size; the true image size
// comes as arguments and padded work-items return.
#include "common.h"
#include "ssao_camera.h"
#include "ssao_records.h"

// NaN fails every comparison, so !(z > 0) catches it; inf and beyond far too.
#define S_BACKGROUND(z, far) (!((z) > 0.0f) || !((z) <= (far)))

// The pixel of a sw x sh source image that level pixel (x, y) reads: every step-th
// (step 2: the top-left of each 2x2 block), clamped to the image.
S_INLINE int source_pixel(int x, int y, int step, int sw, int sh) {
    int sx = x * step, sy = y * step;
    return (sy < sh ? sy : sh - 1) * sw + (sx < sw ? sx : sw - 1);
}

// The view depth of one pixel, z (0 for background), from the depth buffer (world-space
// P/N) or from P transformed to view space by the camera record; the thickness starts as
// SOLID (a -D value: a plane's, solid behind and T^2 still finite), until ssao_thickness
// or ssao_back_thickness write it. `step` = 2 takes the top-left pixel of every 2x2 block
// (half-resolution input).
__kernel void ssao_prep(__global const float* restrict pos, __global const float* restrict depth,
                        int has_depth, int pch, int sw, int sh, int w, int h, int step,
                        float far, __constant float* cam, __global float* restrict zt) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int s = source_pixel(x, y, step, sw, sh);
    float z;
    int bg;
    if (has_depth) {
        z = depth[s];
        bg = S_BACKGROUND(z, far);
    } else {
        float P0 = pos[s * pch], P1 = pos[s * pch + 1], P2 = pos[s * pch + 2];
        z = cam[CAM_ROT + 6] * P0 + cam[CAM_ROT + 7] * P1 + cam[CAM_ROT + 8] * P2 + cam[CAM_TRANS + 2];
        bg = S_BACKGROUND(z, far) || !((P0 - P0) == 0.0f) || !((P1 - P1) == 0.0f);  // inf, NaN
    }
    int i = y * w + x;
    zt[2 * i] = bg ? 0.0f : z;
    zt[2 * i + 1] = SOLID;
}

// The unit normals of eight pixels of the caller's buffer (nch channels, rows nsw wide,
// every nstep-th pixel) at int8 pixel coordinates (qx, qy) of the level, in the caller's
// frame (normal changes are the same in every frame); zero where unusable.
#define V8_UNIT_NORMAL(qx, qy, m0, m1, m2) {                                                \
        int8 ns_ = nch * ((qy) * (nstep * nsw) + (qx) * nstep);                              \
        m0 = V8_GATHER(nrm, ns_); m1 = V8_GATHER(nrm, ns_ + 1); m2 = V8_GATHER(nrm, ns_ + 2); \
        float8 nn_ = m0 * m0 + m1 * m1 + m2 * m2;                                          \
        int8 ok_ = (nn_ > 1e-12f) & (nn_ < 1e30f);                                         \
        float8 k_ = ok_ ? 1.0f / V8_SQRT(ok_ ? nn_ : (float8)(1.0f)) : (float8)(0.0f);    \
        m0 *= k_; m1 *= k_; m2 *= k_;                                                      \
    }

// Thickness from curvature. Where the surface is doubly convex (both principal curvatures
// and kappa_V positive, with radii of curvature below PRM_CHORD_R): the depth of the
// occluder behind its visible point along the view ray, from the osculating circle of the
// surface's section through that ray: a circle of curvature kappa met at cosine n.V to its
// normal has a chord 2 n.V / kappa (a sphere's exact chord), so T = PRM_CHORD_K n.V /
// kappa_V, kappa_V the normal curvature along the view vector's tangent projection t = V -
// (n.V) n. kappa_V = t.S t / t.t from the shape operator S seen through differences of
// position and normal along x and y (central where both neighbours lie on the same
// surface, within 14 degrees of the pixel's tangent plane: a depth edge is not a bend;
// one-sided where one does): t = a dPx + b dPy by least squares, S t = a dnx + b dny; the
// principal curvatures are the eigenvalues of G^-1 II (first and symmetrised second
// fundamental forms of the differences). Elsewhere (a post, a plank, a wall: a pole a few
// pixels wide has no difference across it, and a slab the sparse steps can miss must not
// get thin) PRM_THICK_K / the largest normal change per unit length towards the four
// neighbours, and PRM_THICK_MAX for a radius of curvature of PRM_THICK_FLAT or more. At
// least PRM_THICK_MIN. Level 0 of zt, in place; eight pixels of a row per work-item, as
// ssao_main.
__kernel void ssao_thickness(__global float* restrict zt, __global const float* restrict nrm,
                             int nch, int nsw, int nstep, __constant float* cam,
                             __constant float* prm, int w, int h) {
    int y = get_global_id(1), x0 = 8 * get_global_id(0);
    if (x0 >= w || y >= h) return;
    int ci = nstep == 1 ? CAM_FULL : CAM_HALF;
    float ifx = 1.0f / cam[ci], ify = 1.0f / cam[ci + 1], cx = cam[ci + 2], cy = cam[ci + 3];
    int8 xi = x0 + V8_LANES;
    int8 xc = xi < w ? xi : (int8)(w - 1);
    int8 yv = (int8)(y);
    float8 z = V8_GATHER(zt, 2 * (y * w + xc));
    float8 u0, u1, u2;  // the pixel's normal in the caller's frame, and in view space
    V8_UNIT_NORMAL(xc, yv, u0, u1, u2)
    float8 n0 = cam[CAM_ROT] * u0 + cam[CAM_ROT + 1] * u1 + cam[CAM_ROT + 2] * u2;
    float8 n1 = cam[CAM_ROT + 3] * u0 + cam[CAM_ROT + 4] * u1 + cam[CAM_ROT + 5] * u2;
    float8 n2 = cam[CAM_ROT + 6] * u0 + cam[CAM_ROT + 7] * u1 + cam[CAM_ROT + 8] * u2;
    int8 ok = (z > 0.0f) & ((u0 != 0.0f) | (u1 != 0.0f) | (u2 != 0.0f));
    float8 xf = convert_float8(xc);
    float8 p0 = z * ((xf + 0.5f - cx) * ifx), p1 = z * (((float)y + 0.5f - cy) * ify);
    // differences along x (k 0, 1: the + and - neighbour) and y (k 2, 3), position in view
    // space, normal in the caller's frame (rotated below)
    float8 ax0 = 0.0f, ax1 = 0.0f, ax2 = 0.0f, bx0 = 0.0f, bx1 = 0.0f, bx2 = 0.0f;
    float8 ay0 = 0.0f, ay1 = 0.0f, ay2 = 0.0f, by0 = 0.0f, by1 = 0.0f, by2 = 0.0f;
    int8 okx = 0, oky = 0;
    // the largest squared normal change per unit length, as a fraction cn / cl (no division
    // per neighbour)
    float8 cn = 0.0f, cl = 1.0f;
#pragma unroll
    for (int k = 0; k < 4; k++) {
        int dx = (k == 0) - (k == 1), dy = (k == 2) - (k == 3);
        int8 qx = xc + dx, qy = yv + dy;
        int8 in = ok & (qx >= 0) & (qx < w) & (qy >= 0) & (qy < h);
        qx = V8_CLAMP(qx, (int8)(0), (int8)(w - 1));
        qy = V8_CLAMP(qy, (int8)(0), (int8)(h - 1));
        float8 zq = V8_GATHER(zt, 2 * (qy * w + qx));
        float8 m0, m1, m2;
        V8_UNIT_NORMAL(qx, qy, m0, m1, m2)
        in &= (zq > 0.0f) & ((m0 != 0.0f) | (m1 != 0.0f) | (m2 != 0.0f));
        float8 d0 = zq * ((convert_float8(qx) + 0.5f - cx) * ifx) - p0;
        float8 d1 = zq * ((convert_float8(qy) + 0.5f - cy) * ify) - p1, d2 = zq - z;
        float8 l2 = d0 * d0 + d1 * d1 + d2 * d2, pn = d0 * n0 + d1 * n1 + d2 * n2;
        in &= (l2 > 0.0f) & (pn * pn < 0.0625f * l2);
        float8 f0 = m0 - u0, f1 = m1 - u1, f2 = m2 - u2;
        float8 fn = f0 * f0 + f1 * f1 + f2 * f2;
        int8 up = in & (fn * cl > cn * l2);
        cn = up ? fn : cn;
        cl = up ? l2 : cl;
        float8 sg = in ? (float8)((k & 1) ? -1.0f : 1.0f) : (float8)(0.0f);
        float8 e0 = sg * f0, e1 = sg * f1, e2 = sg * f2;
        if (k < 2) {
            ax0 += sg * d0; ax1 += sg * d1; ax2 += sg * d2; bx0 += e0; bx1 += e1; bx2 += e2;
            okx |= in;
        } else {
            ay0 += sg * d0; ay1 += sg * d1; ay2 += sg * d2; by0 += e0; by1 += e1; by2 += e2;
            oky |= in;
        }
    }
    float cr = prm[PRM_CHORD_R], icr = 1.0f / cr, fl = prm[PRM_THICK_FLAT];
    // a doubly convex surface bends by at least its smaller principal curvature towards
    // every neighbour, so the chord is only looked for where the largest normal change is
    // at least half of 1 / the chord radius (the rest of the work skips flat surfaces)
    int8 pre = okx & oky & (cn * (4.0f * cr * cr) > cl);
    int8 chord = (int8)(0);
    float8 tc = 0.0f;
    int4 p4 = pre.lo | pre.hi;
    int2 p2 = p4.lo | p4.hi;
    if (p2.x | p2.y) {
        // the normal differences in view space
        float8 cx0 = cam[CAM_ROT] * bx0 + cam[CAM_ROT + 1] * bx1 + cam[CAM_ROT + 2] * bx2;
        float8 cx1 = cam[CAM_ROT + 3] * bx0 + cam[CAM_ROT + 4] * bx1 + cam[CAM_ROT + 5] * bx2;
        float8 cx2 = cam[CAM_ROT + 6] * bx0 + cam[CAM_ROT + 7] * bx1 + cam[CAM_ROT + 8] * bx2;
        float8 cy0 = cam[CAM_ROT] * by0 + cam[CAM_ROT + 1] * by1 + cam[CAM_ROT + 2] * by2;
        float8 cy1 = cam[CAM_ROT + 3] * by0 + cam[CAM_ROT + 4] * by1 + cam[CAM_ROT + 5] * by2;
        float8 cy2 = cam[CAM_ROT + 6] * by0 + cam[CAM_ROT + 7] * by1 + cam[CAM_ROT + 8] * by2;
        float8 gxx = ax0 * ax0 + ax1 * ax1 + ax2 * ax2, gyy = ay0 * ay0 + ay1 * ay1 + ay2 * ay2;
        float8 gxy = ax0 * ay0 + ax1 * ay1 + ax2 * ay2;
        float8 det = gxx * gyy - gxy * gxy;
        int8 both = okx & oky & (det > 1e-4f * gxx * gyy);
        float8 idet = 1.0f / (both ? det : (float8)(1.0f));
        // second fundamental form (symmetrised), mean curvature hm, Gaussian curvature kg (the
        // principal curvatures are hm -+ sqrt(hm^2 - kg)); hm stands in for kappa_V in a view
        // straight on
        float8 bxx = cx0 * ax0 + cx1 * ax1 + cx2 * ax2, byy = cy0 * ay0 + cy1 * ay1 + cy2 * ay2;
        float8 bxy = 0.5f * (cy0 * ax0 + cy1 * ax1 + cy2 * ax2 + cx0 * ay0 + cx1 * ay1 + cx2 * ay2);
        float8 hm = 0.5f * (gyy * bxx - 2.0f * gxy * bxy + gxx * byy) * idet;
        float8 kg = (bxx * byy - bxy * bxy) * idet;
        // kmin = hm - sqrt(hm^2 - kg) > 1 / chord radius, without the square root
        float8 hr = hm - icr;
        chord = pre & both & (hr > 0.0f) & (hr * hr > hm * hm - kg);
        int4 c4 = chord.lo | chord.hi;
        int2 c2 = c4.lo | c4.hi;
        if (c2.x | c2.y) {  // the chord, for the few pixels on doubly convex surfaces
            // V = -p / |p|, n.V, t = V - (n.V) n (not normalised: kappa_V divides by t.t)
            float8 il = 1.0f / V8_SQRT(V8_MAX(p0 * p0 + p1 * p1 + z * z, (float8)(1e-30f)));
            float8 v0 = -p0 * il, v1 = -p1 * il, v2 = -z * il;
            float8 nv = V8_MAX(n0 * v0 + n1 * v1 + n2 * v2, (float8)(0.0f));
            float8 t0 = v0 - nv * n0, t1 = v1 - nv * n1, t2 = v2 - nv * n2;
            float8 tt = t0 * t0 + t1 * t1 + t2 * t2;
            float8 tx = ax0 * t0 + ax1 * t1 + ax2 * t2, ty = ay0 * t0 + ay1 * t1 + ay2 * t2;
            float8 sx = cx0 * t0 + cx1 * t1 + cx2 * t2, sy = cy0 * t0 + cy1 * t1 + cy2 * t2;
            float8 al = (gyy * tx - gxy * ty) * idet, be = (gxx * ty - gxy * tx) * idet;
            float8 kt = (al * sx + be * sy) / V8_MAX(tt, (float8)(1e-30f));
            float8 kap = tt > 1e-6f ? kt : hm;
            chord &= kap > icr;
            tc = prm[PRM_CHORD_K] * nv / (chord ? kap : (float8)(1.0f));
        }
    }
    int8 bent = (cn > 0.0f) & (cn * (fl * fl) > cl);
    float8 to = bent ? prm[PRM_THICK_K] * V8_SQRT(cl / (bent ? cn : (float8)(1.0f))) : (float8)(prm[PRM_THICK_MAX]);
    float8 t = chord ? tc : to;
    t = V8_MAX(t, (float8)(prm[PRM_THICK_MIN]));
    float a[8] = {t.s0, t.s1, t.s2, t.s3, t.s4, t.s5, t.s6, t.s7};
    for (int k = 0; k < 8 && x0 + k < w; k++) zt[2 * (y * w + x0 + k) + 1] = a[k];
}

// Thickness from the back-face buffer: the distance from the front to the nearest back
// face along the view ray (SOLID where there is none). Level 0 of zt, in place.
__kernel void ssao_back_thickness(__global const float* restrict back, int bch, int sw, int sh,
                                  int step, float far, __constant float* cam,
                                  __global float* restrict zt, int w, int h) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int s = source_pixel(x, y, step, sw, sh);
    float B0 = back[s * bch], B1 = back[s * bch + 1], B2 = back[s * bch + 2];
    float zb = cam[CAM_ROT + 6] * B0 + cam[CAM_ROT + 7] * B1 + cam[CAM_ROT + 8] * B2 + cam[CAM_TRANS + 2];
    int i = y * w + x;
    float z = zt[2 * i];
    int ok = !S_BACKGROUND(zb, far) && (B0 - B0) == 0.0f && (B1 - B1) == 0.0f && zb > z;
    zt[2 * i + 1] = ok ? S_FMIN(zb - z, SOLID) : SOLID;
}

// Depth levels (McGuire, Mara, Luebke, "Scalable Ambient Obscurance", HPG 2012): the
// samples of pixels with a large screen radius read a decimated copy of zt, so their
// gathers stay in cache. Level L (one buffer; pixel offsets in `lvl`) holds full-res pixel
// (2^L x, 2^L y) at (x, y). A work-item whose largest screen radius r is at least
// 2^(MIP_Q + L) pixels reads level L for all its samples (one level for its eight pixels
// keeps the level's size and grid scalar): each sample snaps to the nearest point of the
// 2^L grid, at most r / 2^(MIP_Q + 1) away, and its position is rebuilt at that pixel's
// exact coordinates, so it is still a true surface point. Unlike SAO the levels are
// decimated, not filtered: a gather never sees a depth that is not in the image. MIP_Q and
// MAX_LEVELS come from the host (-D).

// atan(r), r in [0, 1], by a degree-7 odd polynomial (least squares with minimax weights,
// |error| < 1e-4 rad, far below a sector)
#define VN_ATAN_R(r_, out) {                                                               \
        vf r2_ = (r_) * (r_);                                                              \
        out = (r_) * (0.99921418f + r2_ * (-0.32117884f + r2_ * (0.14627392f + r2_ * -0.03899287f))); \
    }
// The angle th from V in [0, pi] of a direction at (x, y) = (along V, along the side >= 0)
// in the slice plane (atan of the smaller over the larger magnitude, folded into its
// octant), and W there: with c = cos th, s = sin th, W = (nv s^2 + lsg (th - s c)) / 2 =
// hnv y^2 / q2 - hls x y / q2 + hls th, q2 = x^2 + y^2 (hnv = nv / 2, hls = lsg / 2). One
// division serves the ratio and 1 / q2. Past the tangent line (th > tht) W is the open
// weight wt.
#define VN_W(x_, y_, out) {                                                                \
        vf ax_ = VN_FABS(x_), mx_ = V8_MAX(ax_, y_), mn_ = V8_MIN(ax_, y_), th_;           \
        vf q2_ = (x_) * (x_) + (y_) * (y_);                                                \
        vf iq_ = 1.0f / (mx_ * q2_);                                                       \
        VN_ATAN_R(mn_ * q2_ * iq_, th_)                                                    \
        th_ = (y_) > ax_ ? 1.57079633f - th_ : th_;                                        \
        th_ = (x_) < 0.0f ? 3.14159265f - th_ : th_;                                       \
        vf w_ = (hnv * (y_) - hls * (x_)) * ((y_) * mx_ * iq_) + hls * th_;                \
        out = th_ > tht ? wt : w_;                                                         \
    }

#ifdef STEPS  // built with the options of gpgpu_fx.effects.ssao.main_options
// The depth level a group of eight pixels reads (the level table's index): the largest
// screen radius rmax of the group in pixels, at least 2^(MIP_Q + L) for level L.
S_INLINE int depth_level(float rmax, int nlev) {
    int L = ((as_int(rmax) >> 23) & 0xFF) - 127 - MIP_Q;
    return L < 0 ? 0 : (L > nlev ? nlev : L);
}

// Step j of a side: the sample's point of the level's grid (level 0: the nearest pixel),
// kept in float (gxu, gyu) to spare conversions, and clamped to the image (gx, gy; as ints
// qx, qy) with its (z, T) index qi. A step past the image's edge reads the edge pixel and
// carries the edge's plane on (below): near the edges with a long ray most of a side's
// steps are off screen, where they would otherwise hide nothing.
#define S_GRID_POINT(j)                                                                    \
    vf u = ((float)(j) + r2) * (1.0f / (float)STEPS);                                      \
    vf t = g * u * ((1.0f - spc) + spc * u);                                               \
    vf gxu = VN_FLOOR(xl + t * rsx), gyu = VN_FLOOR(yl + t * rsy);                         \
    vf gx = V8_CLAMP(gxu, (vf)(0.0f), lxm), gy = V8_CLAMP(gyu, (vf)(0.0f), lym);           \
    vi qx = CONVERT_VI(gx), qy = CONVERT_VI(gy);                                           \
    vi qi = 2 * (lo + qy * lw + qx);
// whether any lane of a vi is set
S_INLINE int vn_any(vi v) {
#if VL == 16
    int8 a8 = v.lo | v.hi;
#else
    int8 a8 = v;
#endif
    int4 a4 = a8.lo | a8.hi;
    int2 a2 = a4.lo | a4.hi;
    return a2.x | a2.y;
}
// the (z, T) index of the level's grid point midway between (ax_, ay_) and (bx_, by_)
#define S_MIDPOINT(ax_, ay_, bx_, by_)                                                     \
    (2 * (lo + (((ay_) + (by_) + 1) >> 1) * lw + (((ax_) + (bx_) + 1) >> 1)))
// On PoCL at eight pixels a work-item (AVX2 and the like, 16 vector registers) a side
// first computes every step's grid point and gathers, then the steps' arithmetic: the
// gathers are in flight together instead of each step waiting for its own, with the same
// output. At sixteen (AVX-512) the arrays of zmm values cost more than they save
// (docs/pocl.md#avx2); other devices keep the single pass (not measured there).
#if VL == 8 && defined(GFX_POCL)
#define GATHER_AHEAD 1
#else
#define GATHER_AHEAD 0
#endif

// ssao_main: see the top of the file. cam: the camera record (level nstep: 1 full, 2 half
// resolution); prm: the parameter record; lvl: the depth levels' pixel offsets, nlev of
// them past level 0. VL pixels per work-item (8 or 16, a -D option): x = VL
// get_global_id(0) + lane; each group of eight of them reads one depth level, whatever VL.
__kernel void ssao_main(__global const float* restrict zt,
                        __global const float* restrict nrm, int nch, int nsw,
                        int nstep, __constant float* cam, __constant float* prm,
                        int w, int h, __constant int* lvl, int nlev,
                        __global float* restrict out) {
    int y = get_global_id(1), x0 = VL * get_global_id(0);
    if (x0 >= w || y >= h) return;
    int row = y * w;
    if (!(cam[CAM_STATUS] > 0.0f)) {  // a failed camera fit: open
        for (int k = 0; k < VL && x0 + k < w; k++) out[row + x0 + k] = 1.0f;
        return;
    }
    int ci = nstep == 1 ? CAM_FULL : CAM_HALF;
    float fx = cam[ci], fy = cam[ci + 1], cx = cam[ci + 2], cy = cam[ci + 3];
    float ifx = 1.0f / fx, ify = 1.0f / fy;
    vi xi = x0 + VN_LANES;
    vi live = xi < w;
    vi xc = live ? xi : (vi)(w - 1);
    vf xf = CONVERT_VF(xc);
    float yf = (float)y;
    vf z = VN_GATHER(zt, 2 * (row + xc));
    // the pixel's normal from the caller's buffer, rotated to view space and normalised
    vi ns = nch * (y * nstep * nsw + xc * nstep);
    vf N0 = VN_GATHER(nrm, ns), N1 = VN_GATHER(nrm, ns + 1), N2 = VN_GATHER(nrm, ns + 2);
    vf n0 = cam[CAM_ROT] * N0 + cam[CAM_ROT + 1] * N1 + cam[CAM_ROT + 2] * N2;
    vf n1 = cam[CAM_ROT + 3] * N0 + cam[CAM_ROT + 4] * N1 + cam[CAM_ROT + 5] * N2;
    vf n2 = cam[CAM_ROT + 6] * N0 + cam[CAM_ROT + 7] * N1 + cam[CAM_ROT + 8] * N2;
    vf nn = n0 * n0 + n1 * n1 + n2 * n2;
    // foreground with a usable normal; the others compute on stand-in values, written as 1
    vi fg = live & (z > 0.0f) & (nn > 1e-12f) & (nn < 1e30f);
    z = fg ? z : (vf)(1.0f);
    vf ninv = 1.0f / VN_SQRT(fg ? nn : (vf)(1.0f));
    n0 *= ninv; n1 *= ninv; n2 *= ninv;
    // p = z (xi, yi, 1), xi = (x + 0.5 - cx) / fx; V = -p / |p|
    float ax = (0.5f - cx) * ifx, ay = (0.5f - cy) * ify;
    vf xi0 = xf * ifx + ax;
    float yi0 = yf * ify + ay;
    vf p0 = z * xi0, p1 = z * yi0;
    vf pli = -1.0f / VN_SQRT(z * z * (xi0 * xi0 + yi0 * yi0 + 1.0f));
    vf v0 = z * xi0 * pli, v1 = z * yi0 * pli, v2 = z * pli;
    vf nv = V8_MAX(n0 * v0 + n1 * v1 + n2 * v2, (vf)(0.0f));
    // noise: interleaved gradient noise of the pixel, twice (slice angle, step jitter), the
    // jitter's with the x and y weights swapped: IGN at a shifted pixel is the same line
    // pattern, its value the angle's plus a near-constant 0.5-0.7 of a turn, which tied each
    // slice direction to one set of step distances (a bias no blur or seed averages out)
    vf gxn = xf + prm[PRM_SEED_X];
    float gyn = yf + prm[PRM_SEED_Y];
    vf r1 = 0.06711056f * gxn + 0.00583715f * gyn;
    r1 = 52.9829189f * (r1 - VN_FLOOR(r1));
    r1 -= VN_FLOOR(r1);
    vf r2 = 0.00583715f * (gxn + 5.588238f) + 0.06711056f * (gyn + 5.588238f);
    r2 = 52.9829189f * (r2 - VN_FLOOR(r2));
    r2 -= VN_FLOOR(r2);
    // the slice's screen direction (cos phi, sin phi), phi = pi r1 = pi / 2 + th:
    // (-sin th, cos th), sin by its Taylor polynomial to th^9 on [-pi/2, pi/2]
    vf th = 3.14159265f * r1 - 1.57079633f, t2 = th * th;
    vf sth = th * (1.0f - t2 * (1.0f / 6.0f) * (1.0f - t2 * (1.0f / 20.0f) * (1.0f - t2 * (1.0f / 42.0f)
             * (1.0f - t2 * (1.0f / 72.0f)))));
    sth = V8_CLAMP(sth, (vf)(-1.0f), (vf)(1.0f));
    vf sdx = -sth, sdy = VN_SQRT(1.0f - sth * sth);
    // the slice: e = (sdx / fx, sdy / fy, 0) is the screen direction's view-space
    // direction; the plane spanned by V and e, its axis a = e x V (|a|^2 = |e|^2 -
    // (e.V)^2 = |o|^2, o = e - (e.V) V the + side's direction); the projected normal has
    // L^2 = 1 - (n.a)^2 / |a|^2, L cos = n.V, L sin = n.o / |o| (sls, on the + side)
    vf se0 = sdx * ifx, se1 = sdy * ify;
    vf sev = se0 * v0 + se1 * v1;
    vf saa = se0 * se0 + se1 * se1 - sev * sev;
    vf sa0 = se1 * v2, sa1 = -se0 * v2, sa2 = se0 * v1 - se1 * v0;
    vf sna = n0 * sa0 + n1 * sa1 + n2 * sa2;
    vf son = se0 * n0 + se1 * n1 - sev * nv;
    vf irq2 = 1.0f / V8_MAX(saa - sna * sna, (vf)(1e-30f));  // 1 / (t.a), below
    vf iro = 1.0f / VN_SQRT(saa);
    vf ssn = V8_CLAMP(son * VN_SQRT(irq2), (vf)(-1.0f), (vf)(1.0f));  // sin of the normal's angle
    vf sls = son * iro;
    // A sample's offset d = q - p goes into the slice plane along the tangent plane (pixel
    // rounding puts q off the plane; moving it along t = a - n (n.a) keeps a point of the
    // pixel's own tangent plane on the tangent line, so a plane stays open): d'' = d - t k,
    // k = (d.a) / (t.a), t.a = |a|^2 - (n.a)^2. In the plane d'' = dv V + sx o / |o| with
    // dv = d.V + (n.V)(n.a) k and sx = (d.e - (e.V)(d.V) + (n.a)(n.o) k) / |o| (the + side;
    // the - side is -sx): cv, ce0, ce1, cev, cs below fold the constants.
    vf c1 = sna * irq2, cv = nv * c1, cs = c1 * son * iro;
    vf ce0 = se0 * iro, ce1 = se1 * iro, cev = sev * iro;
    // the screen radius, clamped so a pixel at z -> 0 samples a bounded footprint, and the
    // depth level of each group of eight pixels (from its largest radius); the level's
    // size and grid step are per lane, the same across a group
    float rad = prm[PRM_RADIUS], max_px = prm[PRM_MAX_PX];
    vf radx = V8_MIN(rad * fx / z, (vf)(max_px));
    vf rady = V8_MIN(rad * fy / z, (vf)(max_px));
    vf rm = fg ? V8_MAX(radx, rady) : (vf)(0.0f);  // the stand-ins do not choose
#if VL == 16
    int La = depth_level(V8_HMAX(rm.lo), nlev), Lb = depth_level(V8_HMAX(rm.hi), nlev);
#else
    int La = depth_level(V8_HMAX(rm), nlev), Lb = La;
#endif
    vi L = VN_HALVES(La, Lb);
    vi lo = VN_HALVES(lvl[La], lvl[Lb]);
    vi step = (vi)(1) << L;
    vi lw = (w + step - 1) >> L, lh = (h + step - 1) >> L;
    vf lxm = CONVERT_VF(lw - 1), lym = CONVERT_VF(lh - 1);  // the level's last column, row
    vf ls = CONVERT_VF(step), li = 1.0f / ls;
    vf rsx = radx * sdx * li, rsy = rady * sdy * li;  // offsets in level pixels
    vf xl = xf * li + 0.5f, yl = yf * li + 0.5f;     // + 0.5: rounding to the nearest below
    vf lsx = ls * ifx, lsy = ls * ify;
    float ray2 = prm[PRM_RAY2];
#if BIAS
    float bias = prm[PRM_BIAS], bias2 = bias * bias * (bias > 0.0f ? 1.0f : -1.0f);
#endif
    float spc = prm[PRM_SPACING];
#if SCALE
    float scl = prm[PRM_SCALE];
#endif
#if LINK
    // the pixel's own thickness, and its point of the level's grid (clamped: the rounding
    // may put it one past the level's last)
    float lnk = prm[PRM_LINK], ltm = prm[PRM_LINK_TMAX];
    vf tp = VN_GATHER(zt, 2 * (row + xc) + 1);
    vi px0 = V8_MIN(CONVERT_VI(xl), lw - 1), py0 = V8_MIN(CONVERT_VI(yl), lh - 1);
#endif
    vf vis = 0.0f, opn = 0.0f;
    for (int side = 0; side < 2; side++) {
        float g = side ? -1.0f : 1.0f;
        vf lsg = g * sls;  // L sin of the normal's angle to V, on this side
        // the tangent line: cosine -g sin, angle tht from V; W there is the open weight
        vf cst = -g * ssn, snt = VN_SQRT(V8_MAX(1.0f - cst * cst, (vf)(0.0f)));
        vf hnv = 0.5f * nv, hls = 0.5f * lsg, tht, wt = 1.0f;
        VN_ATAN_R(V8_MIN(VN_FABS(cst), snt) / V8_MAX(V8_MAX(VN_FABS(cst), snt), (vf)(1e-30f)), tht)
        tht = snt > VN_FABS(cst) ? 1.57079633f - tht : tht;
        tht = cst < 0.0f ? 3.14159265f - tht : tht;
        wt = hnv * snt * snt + hls * (tht - snt * cst);
        vf iw = wt > 0.0f ? (float)SECTORS / wt : (vf)(0.0f);  // W to sectors
        vf ge0 = g * ce0, ge1 = g * ce1, gev = g * cev, gs = g * cs;
        vu mask = 0;
#if LINK
        // the previous point of this side for linking, first the pixel itself: its grid
        // point, and the mask of the sectors below its front (all, up to the tangent line)
        vu pml = SECTORS >= 32 ? (vu)(0xFFFFFFFFu) : (vu)((1u << (SECTORS & 31)) - 1u);
        vi pok = fg, pqx = px0, pqy = py0;
        vf pqz = z, pte = tp;
        vi poff = (vi)(0);
#endif
        // whether any step of this side leaves the image for any lane: the last one does
        // then (the steps go outward along a line, and the image is convex); and the normal
        // of the edge pixel that last step is clamped to, in view space, for the plane the
        // side carries on past the edge (one gather a side, not one a step)
        int side_off;
        vf e0 = 0.0f, e1 = 0.0f, e2 = 0.0f;
        {
            S_GRID_POINT(STEPS - 1)
            vi offl = (gxu != gx) | (gyu != gy);
            side_off = vn_any(offl);
            if (side_off) {
                vi ne = nch * ((qy << L) * nstep * nsw + (qx << L) * nstep);
                vf E0 = VN_GATHER_IF(nrm, ne, offl), E1 = VN_GATHER_IF(nrm, ne + 1, offl);
                vf E2 = VN_GATHER_IF(nrm, ne + 2, offl);
                e0 = cam[CAM_ROT] * E0 + cam[CAM_ROT + 1] * E1 + cam[CAM_ROT + 2] * E2;
                e1 = cam[CAM_ROT + 3] * E0 + cam[CAM_ROT + 4] * E1 + cam[CAM_ROT + 5] * E2;
                e2 = cam[CAM_ROT + 6] * E0 + cam[CAM_ROT + 7] * E1 + cam[CAM_ROT + 8] * E2;
            }
        }
#if GATHER_AHEAD
        vf gxa[STEPS], gya[STEPS], qza[STEPS], tqa[STEPS];
#if LINK
        vf mza[STEPS];  // the link's midpoint depth (used only where the two are linked)
#endif
#pragma unroll
        for (int j = 0; j < STEPS; j++) {
            S_GRID_POINT(j)
            gxa[j] = gxu; gya[j] = gyu;
            qza[j] = VN_GATHER(zt, qi);
            tqa[j] = VN_GATHER(zt, qi + 1);
#if LINK
            mza[j] = VN_GATHER(zt, S_MIDPOINT(qx, qy, pqx, pqy));
            pqx = qx; pqy = qy;
#endif
        }
#endif
        // unrolled: each step's constants fold, and the gathers of several steps are in
        // flight at once
#pragma unroll
        for (int j = 0; j < STEPS; j++) {
            // the sample's grid point, its depth and thickness (background: depth 0, which
            // fails the test below); d = q - p as (qz - z) uq + z (uq - up), the pixel
            // offset exact (a sample on the pixel itself is d = 0, whatever the compiler
            // contracts), since the difference of two far, nearly equal positions loses
            // every digit otherwise
#if GATHER_AHEAD
            vf gxu = gxa[j], gyu = gya[j], qz = qza[j], tq = tqa[j];
            vf gx = V8_CLAMP(gxu, (vf)(0.0f), lxm), gy = V8_CLAMP(gyu, (vf)(0.0f), lym);
#else
            S_GRID_POINT(j)
            vf qz = VN_GATHER(zt, qi), tq = VN_GATHER(zt, qi + 1);
#endif
            // off screen: the point where the eye ray through the step's own pixel meets
            // the plane through the edge pixel it is clamped to with the side's edge normal
            // (the surface at the edge goes on; open where the ray does not meet it in
            // front), with that edge pixel's thickness
            vi off = (gxu != gx) | (gyu != gy);
            if (side_off) {
                vi gm = off & (qz > 0.0f);
                vf num = e0 * (gx * lsx + ax) + e1 * (gy * lsy + ay) + e2;
                vf den = e0 * (gxu * lsx + ax) + e1 * (gyu * lsy + ay) + e2;
                vf ze = qz * num / (gm ? den : (vf)(1.0f));
                vi hit = gm & (num * den > 0.0f) & (ze > 0.0f) & (ze < 1e30f);
                qz = off ? (hit ? ze : (vf)(0.0f)) : qz;
                gx = off ? gxu : gx;
                gy = off ? gyu : gy;
            }
            vf dz = qz - z;
            vf d0 = dz * (gx * lsx + ax) + z * ((gx * ls - xf) * ifx);
            vf d1 = dz * (gy * lsy + ay) + z * ((gy * ls - yf) * ify);
            vf l2 = d0 * d0 + d1 * d1 + dz * dz;
            vf da = d0 * sa0 + d1 * sa1 + dz * sa2;
            vf dvv = d0 * v0 + d1 * v1 + dz * v2;
            vf dv = dvv + cv * da;
            vf sx = d0 * ge0 + d1 * ge1 - gev * dvv + gs * da;
            vf q2 = dv * dv + sx * sx;
            // in front (qz > 0: not background), not rounded far out of the plane or to the
            // other side (a sample below the tangent plane hides nothing: its sectors are
            // past the tangent line)
            vi ok = (qz > 0.0f) & (q2 > 0.25f * l2) & (sx > 0.0f);
#if BIAS
            // above the article's bias: the sine of the elevation over the tangent plane
            // is n.d / |d''|
            vf dn = d0 * n0 + d1 * n1 + dz * n2;
            ok &= dn * VN_FABS(dn) > bias2 * q2;
#endif
            // the slab from q to q - T V, (dv - s, sx) for s in [0, T] in the plane, cut to
            // the ray length: s in [s0, s1], dv -+ sqrt(R^2 - sx^2) (an occluder whose
            // visible surface is out of reach may still reach in behind it)
#if SCALE
            vf te = tq / (1.0f + scl * VN_SQRT(q2));
#else
            vf te = tq;
#endif
            vf rr = ray2 - sx * sx;
            vf sr = VN_SQRT(V8_MAX(rr, (vf)(0.0f)));
            vf s0 = V8_MAX(dv - sr, (vf)(0.0f)), s1 = V8_MIN(dv + sr, te);
            ok &= (rr > 0.0f) & (s1 > s0);
            vf wf, wb;
            VN_W(dv - s0, sx, wf)
            VN_W(dv - s1, sx, wb)
            // sectors [round(W(front) S / W(tangent)), round(W(back) S / W(tangent))),
            // S = SECTORS (at most the 32 bits of a uint); W is at most W(tangent), so
            // the sector is at most S
            vi bl = CONVERT_VI(VN_RINT(V8_MAX(wf * iw, (vf)(0.0f))));
            vi bh = CONVERT_VI(VN_RINT(V8_MAX(wb * iw, (vf)(0.0f))));
            vu ml = bl >= 32 ? (vu)(0xFFFFFFFFu) : ((vu)(1u) << AS_VU(bl)) - 1u;
            vu mh = bh >= 32 ? (vu)(0xFFFFFFFFu) : ((vu)(1u) << AS_VU(bh)) - 1u;
            mask |= AS_VU(ok) & mh & ~ml;
#if LINK
            // linked points: two consecutive occluders (or the pixel and its first one) are
            // one surface when the depth at the screen midpoint between them lies within tl =
            // link x the larger thickness (at most PRM_LINK_TMAX) of the line joining them (a
            // plane's depth is the harmonic mean of its ends' there, |mz - 2 qz pqz / (qz +
            // pqz)| <= tl); that surface also hides the directions between their fronts, which
            // sparse steps otherwise leave open between slabs. A gap, a far wall behind, fails.
            vf tl = lnk * V8_MIN(V8_MAX(te, pte), (vf)(ltm)), qs = qz + pqz;
            vi lk = ok & pok;
#if GATHER_AHEAD
            vf mz = mza[j];
#else
            vf mz = VN_GATHER_IF(zt, S_MIDPOINT(qx, qy, pqx, pqy), lk);
            pqx = qx; pqy = qy;
#endif
            // two points on the edge's plane carried on are one surface
            lk &= (off & poff) | (VN_FABS(mz * qs - 2.0f * qz * pqz) <= tl * qs);
            poff = off;
            // the sectors between the two fronts: the two masks of the sectors below each
            mask |= AS_VU(lk) & (ml ^ pml);
            pml = ml; pok = ok; pqz = qz; pte = te;
#endif
        }
        vis += wt * (1.0f - CONVERT_VF(VN_POPCOUNT(mask)) * (1.0f / (float)SECTORS));
        opn += wt;
    }
    // occlusion v = 1 - visible / open, the article's intensity, the tone curve
    // v + k v (1 - v) (monotone for |k| <= 1: the role of the final power of HBAO+ and
    // XeGTAO without a pow() call), out as AO = 1 - v
    vf v = opn > 0.0f ? 1.0f - vis / opn : (vf)(0.0f);
    v = V8_CLAMP(v * prm[PRM_INTENSITY], (vf)(0.0f), (vf)(1.0f));
    v += prm[PRM_CONTRAST] * v * (1.0f - v);
    vf ao = fg ? 1.0f - v : (vf)(1.0f);
    const float* a = (const float*)&ao;
    if (x0 + VL <= w) {
#pragma unroll
        for (int k = 0; k < VL; k++) out[row + x0 + k] = a[k];
    } else {
        for (int k = 0; k < VL && x0 + k < w; k++) out[row + x0 + k] = a[k];
    }
}
#endif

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
// background neither receives nor gives (AO 1). BLUR_R (the radius) is a build option so
// the tap loop unrolls; zt: the float2 (z, T) layout. VL pixels of a row per work-item (a
// -D option, as ssao_main) in explicit vectors (docs/pocl.md#explicit-vectors): away from
// the image's edges every tap is a run of VL consecutive pixels, read with plain vector
// loads (the depths as the even elements of the (z, T) run); near the edges the taps
// gather at clamped pixel indices.
#ifdef BLUR_R  // built with -DBLUR_R=radius -DVL=lanes
// the depths of VL consecutive pixels from pixel i of the (z, T) layout
#define VN_Z_RUN(zt, i) ((vf)(VN_LOADU((zt) + 2 * (i)).even, VN_LOADU((zt) + 2 * (i) + VL).even))
// one tap: its AO values a_ and depths zq_ (vf) added with their weights
#define BLUR_TAP(k, a_, zq_) {                                                             \
        float kr_ = (float)(k) * (1.0f / (float)(BLUR_R + 1));                             \
        vf t_ = ((zq_) - zp) * kz, dw_ = 1.0f - t_ * t_;                                   \
        vf wt_ = (((zq_) > 0.0f) & (dw_ > 0.0f)) ? (1.0f - kr_ * kr_) * dw_ : (vf)(0.0f);  \
        sum += wt_ * (a_);                                                                 \
        wsum += wt_;                                                                       \
    }
// the end of a blur pass: foreground gets the weighted mean (wsum >= 1 there), background 1
#define BLUR_STORE(fast)                                                                   \
    vf res = (zp > 0.0f) ? sum / wsum : (vf)(1.0f);                                        \
    if (fast) {                                                                            \
        VN_STOREU(dst + i0, res);                                                          \
    } else {                                                                               \
        const float* r_ = (const float*)&res;                                              \
        for (int k = 0; k < VL && x0 + k < w; k++) dst[i0 + k] = r_[k];                    \
    }

__kernel void ssao_blur_h(__global const float* restrict src, __global const float* restrict zt,
                          int w, int h, float inv_sz, __global float* restrict dst) {
    int y = get_global_id(1), x0 = VL * get_global_id(0);
    if (y >= h || x0 >= w) return;
    int i0 = y * w + x0, row = y * w;
    vi xc = V8_MIN(x0 + VN_LANES, (vi)(w - 1));
    int fast = x0 >= BLUR_R && x0 + VL + BLUR_R <= w;
    vf zp = fast ? VN_Z_RUN(zt, i0) : VN_GATHER(zt, 2 * (row + xc));
    vf kz = inv_sz / zp;
    vf sum = 0.0f, wsum = 0.0f;
    if (fast) {
#pragma unroll
        for (int k = -BLUR_R; k <= BLUR_R; k++) BLUR_TAP(k, VN_LOADU(src + i0 + k), VN_Z_RUN(zt, i0 + k))
    } else {
#pragma unroll
        for (int k = -BLUR_R; k <= BLUR_R; k++) {
            vi q = row + V8_CLAMP(xc + k, (vi)(0), (vi)(w - 1));
            BLUR_TAP(k, VN_GATHER(src, q), VN_GATHER(zt, 2 * q))
        }
    }
    BLUR_STORE(x0 + VL <= w)
}

__kernel void ssao_blur_v(__global const float* restrict src, __global const float* restrict zt,
                          int w, int h, float inv_sz, __global float* restrict dst) {
    int y = get_global_id(1), x0 = VL * get_global_id(0);
    if (y >= h || x0 >= w) return;
    int i0 = y * w + x0;
    vi xc = V8_MIN(x0 + VN_LANES, (vi)(w - 1));
    int fast = x0 + VL <= w;
    vf zp = fast ? VN_Z_RUN(zt, i0) : VN_GATHER(zt, 2 * (y * w + xc));
    vf kz = inv_sz / zp;
    vf sum = 0.0f, wsum = 0.0f;
#pragma unroll
    for (int k = -BLUR_R; k <= BLUR_R; k++) {
        int qrow = S_CLAMPI(y + k, 0, h - 1) * w;
        if (fast) {
            BLUR_TAP(k, VN_LOADU(src + qrow + x0), VN_Z_RUN(zt, qrow + x0))
        } else {
            BLUR_TAP(k, VN_GATHER(src, qrow + xc), VN_GATHER(zt, 2 * (qrow + xc)))
        }
    }
    BLUR_STORE(fast)
}
#endif

// Depth-aware upsampling of half-resolution AO: bilinear weights of the 4 nearest low-res
// pixels (low-res pixel (i, j) sits on full-res pixel (2i, 2j)) times depth_weight; when
// no neighbour has a similar depth, the one closest in depth is taken. lzt, zt: the
// float2 (z, T) layouts of the two levels.
__kernel void ssao_upsample(__global const float* restrict lo, __global const float* restrict lzt,
                            int lw, int lh, __global const float* restrict zt, int w, int h,
                            float inv_sz, __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
    float zp = zt[2 * i];
    float kz = inv_sz / zp;
    int x0 = x >> 1, y0 = y >> 1;
    int x1 = x0 + 1 < lw ? x0 + 1 : lw - 1, y1 = y0 + 1 < lh ? y0 + 1 : lh - 1;
    float fxw = (x & 1) ? 0.5f : 0.0f, fyw = (y & 1) ? 0.5f : 0.0f;
    int q00 = y0 * lw + x0, q10 = y0 * lw + x1, q01 = y1 * lw + x0, q11 = y1 * lw + x1;
    float z00 = lzt[2 * q00], z10 = lzt[2 * q10], z01 = lzt[2 * q01], z11 = lzt[2 * q11];
    float w00 = (1.0f - fxw) * (1.0f - fyw) * depth_weight(z00, zp, kz);
    float w10 = fxw * (1.0f - fyw) * depth_weight(z10, zp, kz);
    float w01 = (1.0f - fxw) * fyw * depth_weight(z01, zp, kz);
    float w11 = fxw * fyw * depth_weight(z11, zp, kz);
    float wsum = w00 + w10 + w01 + w11;
    float sum = w00 * lo[q00] + w10 * lo[q10] + w01 * lo[q01] + w11 * lo[q11];
    // fallback: the neighbour nearest in depth (background neighbours never chosen)
    float d00 = z00 > 0.0f ? S_FABS(z00 - zp) : INFINITY;
    float d10 = z10 > 0.0f ? S_FABS(z10 - zp) : INFINITY;
    float d01 = z01 > 0.0f ? S_FABS(z01 - zp) : INFINITY;
    float d11 = z11 > 0.0f ? S_FABS(z11 - zp) : INFINITY;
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
