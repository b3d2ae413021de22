// Lattice noises with fractals and domain warp (gpgpu_fx.effects.procedural).
//
// Types (NTYPE, WTYPE): 0 value, 1 cubic value, 2 gradient ("perlin"), 3 OpenSimplex2,
// 4 OpenSimplex2S (K.jpg's OpenSimplex2 family: the simplex lattice reached by the skew
// F2 = (sqrt 3 - 1) / 2, vertex kernel (r^2 - |d|^2)^4 (g . d)). FRACTAL: 0 none, 1 fbm,
// 2 ridged, 3 pingpong (FastNoise Lite's semantics). WARP: 0 none, 1 single,
// 2 progressive, 3 independent. TILE: wrap lattice indices with each octave's period.
// The hash primes, warp seed mixes, skews, kernel radii and inverse bounds come from the
// host as -D options (gpgpu_fx/_noise_tables.py); gpgpu_fx/reference/procedural.py is the
// numpy reference.
//
// Layout for PoCL: a work-item walks a run of pixels of one row; octaves are the outer
// loop and pixels the inner one, which LLVM vectorises (branch-free bodies, builtins only).
// The running sum, weight and warped coordinates live in the output and scratch buffers
// between octaves, so any octave count runs in one launch.
#include "common.h"

GFX_INLINE uint lat_hash(uint sm, int X, int Y) {
    return gfx_hash32(sm ^ ((uint)X * LATTICE_PRIME_X) ^ ((uint)Y * LATTICE_PRIME_Y));
}
GFX_INLINE float lat_value(uint h) { return (float)(int)h * 0x1p-31f; }
GFX_INLINE float lat_grad(__constant const float* g, uint h, float dx, float dy) {
    uint k = h >> (32 - GRAD_BITS);
    return g[k] * dx + g[k + N_GRAD] * dy;
}
GFX_INLINE float lerpf(float a, float b, float t) { return gfx_fmaf(t, b - a, a); }

#if TILE
// X mod P for |X| < 2^24 in float arithmetic (integer division does not vectorise); the
// two steps correct the quotient's rounding.
GFX_INLINE int wrapi(int X, float P, float invP) {
    float x = (float)X;
    float r = x - gfx_floorf(x * invP) * P;
    r = r < 0.0f ? r + P : r;
    r = r >= P ? r - P : r;
    return (int)r;
}
#define WRAP(X, P, IP) wrapi((X), (P), (IP))
#else
#define WRAP(X, P, IP) (X)
#endif

// Every noise takes the seed mix, lattice coordinates and the octave's periods (float, with
// their inverses; unused unless TILE).
#define NOISE_ARGS uint sm, float x, float y, __constant const float* g, float Px, float Py, \
                   float iPx, float iPy

GFX_INLINE float noise_value(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float tx = x - fx, ty = y - fy;
    tx = tx * tx * (3.0f - 2.0f * tx);
    ty = ty * ty * (3.0f - 2.0f * ty);
    int X0 = WRAP(X, Px, iPx), X1 = WRAP(X + 1, Px, iPx);
    int Y0 = WRAP(Y, Py, iPy), Y1 = WRAP(Y + 1, Py, iPy);
    float a = lerpf(lat_value(lat_hash(sm, X0, Y0)), lat_value(lat_hash(sm, X1, Y0)), tx);
    float b = lerpf(lat_value(lat_hash(sm, X0, Y1)), lat_value(lat_hash(sm, X1, Y1)), tx);
    return lerpf(a, b, ty);
}

GFX_INLINE float cubicf(float a, float b, float c, float d, float t) {
    float p = (d - c) - (a - b);
    return t * t * t * p + t * t * ((a - b) - p) + t * (c - a) + b;
}

GFX_INLINE float noise_cubic(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float tx = x - fx, ty = y - fy;
    int Xs0 = WRAP(X - 1, Px, iPx), Xs1 = WRAP(X, Px, iPx);
    int Xs2 = WRAP(X + 1, Px, iPx), Xs3 = WRAP(X + 2, Px, iPx);
    float r[4];
#pragma unroll
    for (int j = 0; j < 4; j++) {
        int Yj = WRAP(Y - 1 + j, Py, iPy);
        r[j] = cubicf(lat_value(lat_hash(sm, Xs0, Yj)), lat_value(lat_hash(sm, Xs1, Yj)),
                      lat_value(lat_hash(sm, Xs2, Yj)), lat_value(lat_hash(sm, Xs3, Yj)), tx);
    }
    return cubicf(r[0], r[1], r[2], r[3], ty) * INV_BOUND_CUBIC;
}

GFX_INLINE float quintic(float t) {
    return t * t * t * gfx_fmaf(t, gfx_fmaf(t, 6.0f, -15.0f), 10.0f);
}

GFX_INLINE float noise_perlin(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float dx = x - fx, dy = y - fy;
    int X0 = WRAP(X, Px, iPx), X1 = WRAP(X + 1, Px, iPx);
    int Y0 = WRAP(Y, Py, iPy), Y1 = WRAP(Y + 1, Py, iPy);
    float u = quintic(dx), v = quintic(dy);
    float a = lerpf(lat_grad(g, lat_hash(sm, X0, Y0), dx, dy),
                    lat_grad(g, lat_hash(sm, X1, Y0), dx - 1.0f, dy), u);
    float b = lerpf(lat_grad(g, lat_hash(sm, X0, Y1), dx, dy - 1.0f),
                    lat_grad(g, lat_hash(sm, X1, Y1), dx - 1.0f, dy - 1.0f), u);
    return lerpf(a, b, v) * INV_BOUND_PERLIN;
}

// One simplex vertex: (r^2 - |d|^2)^4 (g . d), zero outside the radius.
GFX_INLINE float simplex_vertex(__constant const float* g, uint sm, int I, int J, float dx,
                                float dy, float r2) {
    float a = r2 - dx * dx - dy * dy;
    a = a > 0.0f ? a : 0.0f;
    a *= a;
    return a * a * lat_grad(g, lat_hash(sm, I, J), dx, dy);
}

// Skew to the simplex lattice: the point's cell (I, J) and its unskewed offset (x0, y0)
// from vertex (I, J); the two triangles of a cell split at xi = yi.
#define SIMPLEX_SETUP                                                                       \
    float s_ = (x + y) * SKEW_F2;                                                           \
    float xs = x + s_, ys = y + s_;                                                         \
    float fI = gfx_floorf(xs), fJ = gfx_floorf(ys);                                         \
    int I = (int)fI, J = (int)fJ;                                                           \
    float xi = xs - fI, yi = ys - fJ;                                                       \
    float t_ = (xi + yi) * SKEW_G2;                                                         \
    float x0 = xi - t_, y0 = yi - t_;

GFX_INLINE float noise_os2(NOISE_ARGS) {
    SIMPLEX_SETUP
    // the triangle's vertices: (I, J), (I + 1, J + 1) and (I + 1, J) or (I, J + 1)
    int up = xi > yi;
    int i1 = up ? 1 : 0, j1 = 1 - i1;
    float n = simplex_vertex(g, sm, I, J, x0, y0, OS2_R2);
    n += simplex_vertex(g, sm, I + i1, J + j1, x0 - (float)i1 + SKEW_G2, y0 - (float)j1 + SKEW_G2,
                        OS2_R2);
    n += simplex_vertex(g, sm, I + 1, J + 1, x0 - 1.0f + 2.0f * SKEW_G2,
                        y0 - 1.0f + 2.0f * SKEW_G2, OS2_R2);
    return n * INV_BOUND_OS2;
}

// OpenSimplex2S: (I, J), (I + 1, J + 1) and two more chosen by region, which between them
// cover every vertex within the radius 2/3 (the tests check against a sum over all).
GFX_INLINE float noise_os2s(NOISE_ARGS) {
    SIMPLEX_SETUP
    float xmyi = xi - yi;
    int upper = xi + yi > 1.0f;
    // vertex A: upper: (2, 1) if xi + xmyi > 1 else (0, 1); lower: (-1, 0) if xi + xmyi < 0
    // else (1, 0). Vertex B: upper: (1, 2) if yi - xmyi > 1 else (1, 0); lower: (0, -1) if
    // yi < xmyi else (0, 1).
    int ai = upper ? (xi + xmyi > 1.0f ? 2 : 0) : (xi + xmyi < 0.0f ? -1 : 1);
    int aj = upper ? 1 : 0;
    int bi = upper ? 1 : 0;
    int bj = upper ? (yi - xmyi > 1.0f ? 2 : 0) : (yi < xmyi ? -1 : 1);
    float n = simplex_vertex(g, sm, I, J, x0, y0, OS2S_R2);
    n += simplex_vertex(g, sm, I + 1, J + 1, x0 - 1.0f + 2.0f * SKEW_G2,
                        y0 - 1.0f + 2.0f * SKEW_G2, OS2S_R2);
    float ga = (float)(ai + aj) * SKEW_G2, gb = (float)(bi + bj) * SKEW_G2;
    n += simplex_vertex(g, sm, I + ai, J + aj, x0 - (float)ai + ga, y0 - (float)aj + ga, OS2S_R2);
    n += simplex_vertex(g, sm, I + bi, J + bj, x0 - (float)bi + gb, y0 - (float)bj + gb, OS2S_R2);
    return n * INV_BOUND_OS2S;
}

// Type dispatch on a compile-time constant: the switch folds away once inlined.
GFX_INLINE float noise_of(const int type, NOISE_ARGS) {
    if (type == 0) return noise_value(sm, x, y, g, Px, Py, iPx, iPy);
    if (type == 1) return noise_cubic(sm, x, y, g, Px, Py, iPx, iPy);
    if (type == 2) return noise_perlin(sm, x, y, g, Px, Py, iPx, iPy);
    if (type == 3) return noise_os2(sm, x, y, g, Px, Py, iPx, iPy);
    return noise_os2s(sm, x, y, g, Px, Py, iPx, iPy);
}

// Triangle wave of period 2 (FastNoise Lite's ping-pong).
GFX_INLINE float ping_pong(float t) {
    t -= (float)(int)(t * 0.5f) * 2.0f;
    return t < 1.0f ? t : 2.0f - t;
}

// Octave table rows: (freq x, freq y, period x, period y) (periods 0 without TILE).
#define OCT_LOAD(tab, o)                                                                    \
    float4 r_ = tab[o];                                                                     \
    float ofx = r_.x, ofy = r_.y, oPx = r_.z, oPy = r_.w;                                   \
    float oiPx = oPx > 0.0f ? 1.0f / oPx : 0.0f, oiPy = oPy > 0.0f ? 1.0f / oPy : 0.0f;

// Fractal parameters: fp = (bounding, gain, weighted strength, ping-pong strength).
// POS(q, px, py) sets the coordinates of element q; SUM and AMP name its running sum and
// weight (global memory), written at octave 0.
#define FRACTAL_PASS(POS, SUM, AMP)                                                         \
    for (int o = 0; o < noct; o++) {                                                        \
        OCT_LOAD(oct, o)                                                                    \
        uint sm = gfx_hash32(seed + (uint)o);                                               \
        for (int q = s; q < e; q++) {                                                       \
            float px, py;                                                                   \
            POS(q, px, py);                                                                 \
            float n = noise_of(NTYPE, sm, px * ofx, py * ofy, g, oPx, oPy, oiPx, oiPy);      \
            FRACTAL_STEP(SUM(q), AMP(q))                                                    \
        }                                                                                   \
    }

#if FRACTAL == 0
#define FRACTAL_STEP(sum, amp) sum = n;
#else
#if FRACTAL == 1
#define FRACTAL_TERM float v = n, w = (n < 1.0f ? n + 1.0f : 2.0f) * 0.5f;
#elif FRACTAL == 2
#define FRACTAL_TERM float a_ = gfx_fabsf(n), v = 1.0f - 2.0f * a_, w = 1.0f - a_;
#else
#define FRACTAL_TERM float w = ping_pong((n + 1.0f) * fp.w), v = (w - 0.5f) * 2.0f;
#endif
#define FRACTAL_STEP(sum, amp)                                                              \
    {                                                                                       \
        FRACTAL_TERM                                                                        \
        float am = o ? amp : fp.x;                                                          \
        sum = (o ? sum : 0.0f) + v * am;                                                    \
        amp = am * lerpf(1.0f, w, fp.z) * fp.y;                                             \
    }
#endif

// Warp: wp = (amplitude of octave 0, gain); per warp octave k the displacement is sampled
// at the point warped so far (progressive) or at the original point (single, independent).
#define WARP_PASS(POS, WX, WY)                                                              \
    float ak = wp.x;                                                                        \
    for (int k = 0; k < nwoct; k++, ak *= wp.y) {                                           \
        OCT_LOAD(woct, k)                                                                   \
        uint smk = gfx_hash32(seed + (uint)k);                                              \
        uint sa = smk ^ WARP_MIX_X, sb = smk ^ WARP_MIX_Y;                                  \
        for (int q = s; q < e; q++) {                                                       \
            float px, py;                                                                   \
            POS(q, px, py);                                                                 \
            float cx = k ? WX(q) : px, cy = k ? WY(q) : py;                                 \
            float sx = WARP == 2 ? cx : px, sy = WARP == 2 ? cy : py;                       \
            float lx = sx * ofx, ly = sy * ofy;                                             \
            float dx = noise_of(WTYPE, sa, lx, ly, g, oPx, oPy, oiPx, oiPy);                \
            float dy = noise_of(WTYPE, sb, lx, ly, g, oPx, oPy, oiPx, oiPy);                \
            WX(q) = gfx_fmaf(ak, dx, cx);                                                   \
            WY(q) = gfx_fmaf(ak, dy, cy);                                                   \
        }                                                                                   \
    }

#define COMMON_ARGS                                                                         \
    __constant const float* g, __constant const float4* oct, int noct, float4 fp, uint seed, \
        __constant const float4* woct, int nwoct, float2 wp

// Image of W x H pixels: pixel (j, i) at coordinates (i + 0.5 + ox, j + 0.5 + oy), each
// work-item a run of seg pixels of one row. ampb, wxb, wyb: a float per pixel each (running
// weight, warped x, warped y), separate buffers so the vectoriser knows they do not alias.
__kernel void proc_image(__global float* restrict out, __global float* restrict ampb,
                         __global float* restrict wxb, __global float* restrict wyb, int W,
                         int H, int seg, float ox, float oy, COMMON_ARGS) {
    int nseg = (W + seg - 1) / seg;
    int gid = get_global_id(0);
    int row = gid / nseg;
    if (row >= H) return;
    int s = (gid - row * nseg) * seg;
    int e = min(s + seg, W);
    __global float* o_row = out + (size_t)row * W;
    __global float* amp_row = ampb + (size_t)row * W;
    __global float* wx_row = wxb + (size_t)row * W;
    __global float* wy_row = wyb + (size_t)row * W;
    float py_row = (float)row + 0.5f + oy;
#define PIX(q, px, py) px = (float)(q) + 0.5f + ox, py = py_row
#define WXR(q) wx_row[q]
#define WYR(q) wy_row[q]
#define OUTR(q) o_row[q]
#define AMPR(q) amp_row[q]
#if WARP
    WARP_PASS(PIX, WXR, WYR)
#define WPIX(q, px, py) px = wx_row[q], py = wy_row[q]
    FRACTAL_PASS(WPIX, OUTR, AMPR)
#undef WPIX
#else
    FRACTAL_PASS(PIX, OUTR, AMPR)
#endif
#undef PIX
#undef WXR
#undef WYR
#undef OUTR
#undef AMPR
}

// The warped coordinates of every pixel (x and y planes), for noises evaluated elsewhere
// (cellular).
__kernel void proc_warp_image(__global float* restrict wxb, __global float* restrict wyb, int W,
                              int H, int seg, float ox, float oy, COMMON_ARGS) {
    int nseg = (W + seg - 1) / seg;
    int gid = get_global_id(0);
    int row = gid / nseg;
    if (row >= H) return;
    int s = (gid - row * nseg) * seg;
    int e = min(s + seg, W);
    __global float* wx_row = wxb + (size_t)row * W;
    __global float* wy_row = wyb + (size_t)row * W;
    float py_row = (float)row + 0.5f + oy;
#define PIX(q, px, py) px = (float)(q) + 0.5f + ox, py = py_row
#define WXR(q) wx_row[q]
#define WYR(q) wy_row[q]
    WARP_PASS(PIX, WXR, WYR)
#undef PIX
#undef WXR
#undef WYR
}

// Arbitrary points (xs[k], ys[k]) in coordinate units, n of them, chunk per work-item;
// ampb, wxb, wyb as for the image (n floats each).
__kernel void proc_points(__global const float* restrict xs, __global const float* restrict ys,
                          __global float* restrict out, __global float* restrict ampb,
                          __global float* restrict wxb, __global float* restrict wyb, int n,
                          int chunk, COMMON_ARGS) {
    int s = get_global_id(0) * chunk;
    if (s >= n) return;
    int e = min(s + chunk, n);
#define PTS(q, px, py) px = xs[q], py = ys[q]
#define WXP(q) wxb[q]
#define WYP(q) wyb[q]
#define OUTP(q) out[q]
#define AMPP(q) ampb[q]
#if WARP
    WARP_PASS(PTS, WXP, WYP)
#define WPTS(q, px, py) px = wxb[q], py = wyb[q]
    FRACTAL_PASS(WPTS, OUTP, AMPP)
#undef WPTS
#else
    FRACTAL_PASS(PTS, OUTP, AMPP)
#endif
}
