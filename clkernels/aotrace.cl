// Monte-Carlo ray-traced ambient occlusion of an analytic scene: the ground truth SSAO is
// calibrated against. Per G-buffer pixel (view-space P, N): `spp` cosine-weighted
// hemisphere rays (stratified sqrt(spp) x sqrt(spp) grid, jittered by a seeded hash) from
// P + eps N; AO is the share of rays that hit no primitive within ray length R (1 = open,
// as Cycles' AO pass). Cosine weighting makes this the open part of the irradiance (the
// usual AO definition, and the one the closed forms in gpgpu_fx.scenes.gbuffer use).
//
// Primitives: 16 floats each, [0] = type.
//   0 sphere: [1..3] centre, [4] radius
//   1 plane:  [1..3] unit normal n, [4] d  (points with dot(n, x) = d)
//   2 box:    [1..3] centre, [4..6] half extents, [7..9] [10..12] [13..15] unit axes
//   3 capped cylinder: [1..3] centre, [4] radius, [5] half length, [7..9] unit axis
#include "common.h"

inline uint hash_u32(uint x) {  // PCG-style integer hash (O'Neill's PCG output function)
    x = x * 747796405u + 2891336453u;
    uint w = ((x >> ((x >> 28u) + 4u)) ^ x) * 277803737u;
    return (w >> 22u) ^ w;
}

inline float u01(uint h) { return (float)(h >> 8) * (1.0f / 16777216.0f); }

inline int hit_any(__global const float* prims, int nprims, float3 o, float3 d, float tmin, float tmax) {
    for (int k = 0; k < nprims; k++) {
        __global const float* q = prims + 16 * k;
        int type = (int)q[0];
        if (type == 0) {
            float3 oc = o - (float3)(q[1], q[2], q[3]);
            float b = dot(oc, d);
            float c = dot(oc, oc) - q[4] * q[4];
            float disc = b * b - c;
            if (disc >= 0.0f) {
                float s = sqrt(disc);
                float t0 = -b - s, t1 = -b + s;
                float t = t0 > tmin ? t0 : t1;
                if (t > tmin && t < tmax) return 1;
            }
        } else if (type == 1) {
            float3 n = (float3)(q[1], q[2], q[3]);
            float dn = dot(n, d);
            if (dn != 0.0f) {
                float t = (q[4] - dot(n, o)) / dn;
                if (t > tmin && t < tmax) return 1;
            }
        } else if (type == 3) {
            // the ray's interval inside the infinite cylinder, clipped to the caps' slab
            float3 ax = (float3)(q[7], q[8], q[9]);
            float3 rel = o - (float3)(q[1], q[2], q[3]);
            float oa = dot(rel, ax), da = dot(d, ax);
            float3 op = rel - oa * ax, dp = d - da * ax;
            float A = dot(dp, dp), B = dot(op, dp), C = dot(op, op) - q[4] * q[4];
            float tn = -INFINITY, tf = INFINITY;
            if (A > 1e-12f) {
                float disc = B * B - A * C;
                if (disc < 0.0f) continue;
                float s = sqrt(disc);
                tn = (-B - s) / A;
                tf = (-B + s) / A;
            } else if (C > 0.0f) {
                continue;
            }
            if (fabs(da) < 1e-12f) {
                if (fabs(oa) > q[5]) continue;
            } else {
                float ta = (-q[5] - oa) / da, tb = (q[5] - oa) / da;
                tn = fmax(tn, fmin(ta, tb));
                tf = fmin(tf, fmax(ta, tb));
            }
            if (tn <= tf) {
                float t = tn > tmin ? tn : tf;
                if (t > tmin && t < tmax) return 1;
            }
        } else {
            float3 rel = o - (float3)(q[1], q[2], q[3]);
            float tn = -INFINITY, tf = INFINITY;
            for (int a = 0; a < 3; a++) {
                float3 ax = (float3)(q[7 + 3 * a], q[8 + 3 * a], q[9 + 3 * a]);
                float oa = dot(rel, ax), da = dot(d, ax), he = q[4 + a];
                if (fabs(da) < 1e-12f) {
                    if (fabs(oa) > he) { tn = INFINITY; }
                } else {
                    float ta = (-he - oa) / da, tb = (he - oa) / da;
                    tn = fmax(tn, fmin(ta, tb));
                    tf = fmin(tf, fmax(ta, tb));
                }
            }
            if (tn <= tf) {
                float t = tn > tmin ? tn : tf;
                if (t > tmin && t < tmax) return 1;
            }
        }
    }
    return 0;
}

__kernel void aotrace(__global const float* restrict pos, __global const float* restrict nrm,
                      int w, int h, __global const float* restrict prims, int nprims,
                      float ray_len, int strata, uint seed, __global float* restrict out) {
    int x = get_global_id(0), y = get_global_id(1);
    if (x >= w || y >= h) return;
    int i = y * w + x;
    float3 p = (float3)(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    float3 n = (float3)(nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]);
    if (!(p.z > 0.0f) || !isfinite(p.z) || !(dot(n, n) > 0.5f)) {
        out[i] = 1.0f;
        return;
    }
    // Orthonormal basis around n (Duff et al., "Building an Orthonormal Basis, Revisited").
    float sg = n.z >= 0.0f ? 1.0f : -1.0f;
    float a = -1.0f / (sg + n.z);
    float b = n.x * n.y * a;
    float3 t1 = (float3)(1.0f + sg * n.x * n.x * a, sg * b, -sg * n.x);
    float3 t2 = (float3)(b, sg + n.y * n.y * a, -n.y);
    float eps = 1e-4f * (1.0f + length(p));
    float3 o = p + n * eps;
    int hits = 0;
    uint base = hash_u32((uint)i ^ hash_u32(seed));
    for (int s = 0; s < strata * strata; s++) {
        uint hs = hash_u32(base + (uint)s * 0x9E3779B9u);
        float r1 = ((float)(s % strata) + u01(hs)) / (float)strata;
        float r2 = ((float)(s / strata) + u01(hash_u32(hs))) / (float)strata;
        // Cosine-weighted direction (Malley's method): disk sample lifted to the hemisphere.
        float phi = 6.28318531f * r1;
        float sr = sqrt(r2);
        float3 d = t1 * (sr * cos(phi)) + t2 * (sr * sin(phi)) + n * sqrt(fmax(0.0f, 1.0f - r2));
        hits += hit_any(prims, nprims, o, d, 0.0f, ray_len);
    }
    out[i] = 1.0f - (float)hits / (float)(strata * strata);
}
