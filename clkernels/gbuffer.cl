// G-buffer helpers of SSAO (gpgpu_fx/effects/gbuffer.py): view-space positions from a depth
// channel, normals from positions, and the composite of a colour with an AO channel.
// View space: camera at the origin looking down +z, x right, y down.
#include "common.h"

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
