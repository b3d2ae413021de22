// Lattice noises with fractals and domain warp, in 2D and 3D (gpgpu_fx.effects.procedural).
//
// Types (NTYPE, WTYPE): 0 value, 1 cubic value, 2 gradient ("perlin"), 3 OpenSimplex2,
// 4 OpenSimplex2S (K.jpg's OpenSimplex2 family: in 2D the simplex lattice reached by the
// skew F2 = (sqrt 3 - 1) / 2, in 3D the rotated body-centred cubic lattice; vertex kernel
// (r^2 - |d|^2)^4 (g . d)). DIM: 2 or 3. FRACTAL: 0 none, 1 fbm, 2 ridged, 3 pingpong
// (FastNoise Lite's semantics). WARP: 0 none, 1 single, 2 progressive, 3 independent.
// WARP_ONLY: write the warped coordinates only (for noises evaluated elsewhere: cellular).
// TILE: wrap lattice indices with each octave's period. The hash primes, warp seed mixes,
// skews, kernel radii and inverse bounds come from the host as -D options
// (gpgpu_fx/_noise_tables.py); gpgpu_fx/reference/procedural.py is the numpy reference.
//
// Layout for PoCL: a work-item walks a run of samples (a row of an image or volume, or a
// chunk of points); octaves are the outer loop and samples the inner one, which LLVM
// vectorises (branch-free bodies, builtins only). The running sum, weight and warped
// coordinates live in the output and scratch buffers between octaves, so any octave count
// runs in one launch.
#include "common.h"

#if DIM == 3
#define IF3(...) __VA_ARGS__
#define ZREAD(buf, q) buf[q]
#else
#define IF3(...)
#define ZREAD(buf, q) 0.0f
#endif

GFX_INLINE float lat_value(uint h) { return (float)(int)h * 0x1p-31f; }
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

GFX_INLINE float cubicf(float a, float b, float c, float d, float t) {
    float p = (d - c) - (a - b);
    return t * t * t * p + t * t * ((a - b) - p) + t * (c - a) + b;
}

// Cubic value noise: the four wrapped x indices around the point's cell (X - 1 .. X + 2),
// and the cubic along x of the values hashed by HASH(x index) at fraction t.
#define CUBIC_XS                                                                            \
    int Xs0 = WRAP(X - 1, P.x, iP.x), Xs1 = WRAP(X, P.x, iP.x);                             \
    int Xs2 = WRAP(X + 1, P.x, iP.x), Xs3 = WRAP(X + 2, P.x, iP.x);
#define CUBIC_ALONG_X(HASH, t)                                                              \
    cubicf(lat_value(HASH(Xs0)), lat_value(HASH(Xs1)), lat_value(HASH(Xs2)),                \
           lat_value(HASH(Xs3)), t)

GFX_INLINE float quintic(float t) {
    return t * t * t * gfx_fmaf(t, gfx_fmaf(t, 6.0f, -15.0f), 10.0f);
}

GFX_INLINE float hermite(float t) { return t * t * (3.0f - 2.0f * t); }

// Every noise takes the seed mix, lattice coordinates, the gradient table and the octave's
// periods (with their inverses; unused unless TILE); the table g is the 2D gradients'.
#define NOISE_ARGS uint sm, float x, float y, float z, __constant const float* g, float4 P, \
                   float4 iP

#if DIM == 2
// -- 2D -------------------------------------------------------------------------------------
GFX_INLINE uint lat_hash(uint sm, int X, int Y) {
    return gfx_hash32(sm ^ ((uint)X * LATTICE_PRIME_X) ^ ((uint)Y * LATTICE_PRIME_Y));
}
GFX_INLINE float lat_grad(__constant const float* g, uint h, float dx, float dy) {
    uint k = h >> (32 - GRAD_BITS);
    return g[k] * dx + g[k + N_GRAD] * dy;
}

GFX_INLINE float noise_value(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float tx = hermite(x - fx), ty = hermite(y - fy);
    int X0 = WRAP(X, P.x, iP.x), X1 = WRAP(X + 1, P.x, iP.x);
    int Y0 = WRAP(Y, P.y, iP.y), Y1 = WRAP(Y + 1, P.y, iP.y);
    float a = lerpf(lat_value(lat_hash(sm, X0, Y0)), lat_value(lat_hash(sm, X1, Y0)), tx);
    float b = lerpf(lat_value(lat_hash(sm, X0, Y1)), lat_value(lat_hash(sm, X1, Y1)), tx);
    return lerpf(a, b, ty);
}

GFX_INLINE float noise_cubic(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float tx = x - fx, ty = y - fy;
    CUBIC_XS
    float r[4];
#pragma unroll
    for (int j = 0; j < 4; j++) {
        int Yj = WRAP(Y - 1 + j, P.y, iP.y);
#define H2(i) lat_hash(sm, i, Yj)
        r[j] = CUBIC_ALONG_X(H2, tx);
#undef H2
    }
    return cubicf(r[0], r[1], r[2], r[3], ty) * INV_BOUND_CUBIC;
}

GFX_INLINE float noise_perlin(NOISE_ARGS) {
    float fx = gfx_floorf(x), fy = gfx_floorf(y);
    int X = (int)fx, Y = (int)fy;
    float dx = x - fx, dy = y - fy;
    int X0 = WRAP(X, P.x, iP.x), X1 = WRAP(X + 1, P.x, iP.x);
    int Y0 = WRAP(Y, P.y, iP.y), Y1 = WRAP(Y + 1, P.y, iP.y);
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

#else
// -- 3D -------------------------------------------------------------------------------------
// 3D lattice hash: the xor of the primed indices times an odd constant, folded (FastNoise
// Lite's form; a third of lowbias32's cost, and the 3D kernels hash many vertices).
GFX_INLINE uint lat_hash3(uint sm, int X, int Y, int Z) {
    uint h = (sm ^ ((uint)X * LATTICE_PRIME_X) ^ ((uint)Y * LATTICE_PRIME_Y) ^
              ((uint)Z * LATTICE_PRIME_Z)) * HASH3_MUL;
    return h ^ (h >> 15);
}

// g . d for Perlin's 2002 gradients (the 12 cube edges, 4 of them twice), picked by the top
// 4 bits k of the hash with his selection: u = x if k < 8 else y; v = y if k < 4, x if k is
// 12 or 14, else z; bits 0 and 1 of k negate u and v. |g| = sqrt 2 (the host folds 1/sqrt 2
// into the bound).
GFX_INLINE float lat_grad3(__constant const float* g, uint h, float dx, float dy, float dz) {
    uint k = h >> 28;
    float u = k < 8u ? dx : dy;
    float v = k < 4u ? dy : ((k == 12u || k == 14u) ? dx : dz);
    u = as_float(as_uint(u) ^ ((h << 3) & 0x80000000u));
    v = as_float(as_uint(v) ^ ((h << 2) & 0x80000000u));
    return u + v;
}

// The lattice cell of (x, y, z): integer corner (X, Y, Z), fraction (fx, fy, fz).
#define CELL3                                                                               \
    float cx_ = gfx_floorf(x), cy_ = gfx_floorf(y), cz_ = gfx_floorf(z);                    \
    int X = (int)cx_, Y = (int)cy_, Z = (int)cz_;                                           \
    float fx = x - cx_, fy = y - cy_, fz = z - cz_;

GFX_INLINE float noise_value(NOISE_ARGS) {
    CELL3
    float tx = hermite(fx), ty = hermite(fy), tz = hermite(fz);
    int X0 = WRAP(X, P.x, iP.x), X1 = WRAP(X + 1, P.x, iP.x);
    int Y0 = WRAP(Y, P.y, iP.y), Y1 = WRAP(Y + 1, P.y, iP.y);
    int Z0 = WRAP(Z, P.z, iP.z), Z1 = WRAP(Z + 1, P.z, iP.z);
#define V3(i, j, k) lat_value(lat_hash3(sm, i, j, k))
    float a = lerpf(lerpf(V3(X0, Y0, Z0), V3(X1, Y0, Z0), tx),
                    lerpf(V3(X0, Y1, Z0), V3(X1, Y1, Z0), tx), ty);
    float b = lerpf(lerpf(V3(X0, Y0, Z1), V3(X1, Y0, Z1), tx),
                    lerpf(V3(X0, Y1, Z1), V3(X1, Y1, Z1), tx), ty);
    return lerpf(a, b, tz);
}

GFX_INLINE float noise_cubic(NOISE_ARGS) {
    CELL3
    CUBIC_XS
    float rz[4];
#pragma unroll
    for (int k = 0; k < 4; k++) {
        int Zk = WRAP(Z - 1 + k, P.z, iP.z);
        float ry[4];
#pragma unroll
        for (int j = 0; j < 4; j++) {
            int Yj = WRAP(Y - 1 + j, P.y, iP.y);
#define H3(i) lat_hash3(sm, i, Yj, Zk)
            ry[j] = CUBIC_ALONG_X(H3, fx);
#undef H3
        }
        rz[k] = cubicf(ry[0], ry[1], ry[2], ry[3], fy);
    }
    return cubicf(rz[0], rz[1], rz[2], rz[3], fz) * INV_BOUND_CUBIC;
#undef V3
}

GFX_INLINE float noise_perlin(NOISE_ARGS) {
    CELL3
    int X0 = WRAP(X, P.x, iP.x), X1 = WRAP(X + 1, P.x, iP.x);
    int Y0 = WRAP(Y, P.y, iP.y), Y1 = WRAP(Y + 1, P.y, iP.y);
    int Z0 = WRAP(Z, P.z, iP.z), Z1 = WRAP(Z + 1, P.z, iP.z);
    float u = quintic(fx), v = quintic(fy), w = quintic(fz);
    float gx = fx - 1.0f, gy = fy - 1.0f, gz = fz - 1.0f;
#define G3(i, j, k, dx, dy, dz) lat_grad3(g, lat_hash3(sm, i, j, k), dx, dy, dz)
    float a = lerpf(lerpf(G3(X0, Y0, Z0, fx, fy, fz), G3(X1, Y0, Z0, gx, fy, fz), u),
                    lerpf(G3(X0, Y1, Z0, fx, gy, fz), G3(X1, Y1, Z0, gx, gy, fz), u), v);
    float b = lerpf(lerpf(G3(X0, Y0, Z1, fx, fy, gz), G3(X1, Y0, Z1, gx, fy, gz), u),
                    lerpf(G3(X0, Y1, Z1, fx, gy, gz), G3(X1, Y1, Z1, gx, gy, gz), u), v);
#undef G3
    return lerpf(a, b, w) * INV_BOUND_PERLIN;
}

// One BCC vertex: (r^2 - |d|^2)^4 (g . d), zero outside the radius.
GFX_INLINE float bcc_vertex(__constant const float* g, uint sm, int I, int J, int K, float dx,
                            float dy, float dz, float r2) {
    float a = r2 - dx * dx - dy * dy - dz * dz;
    a = a > 0.0f ? a : 0.0f;
    a *= a;
    return a * a * lat_grad3(g, lat_hash3(sm, I, J, K), dx, dy, dz);
}

// The rotation (a half turn about the main diagonal), then the cell of grid A (integer
// points) in the rotated frame: corner (X, Y, Z), fraction (fx, fy, fz). Grid B's points
// are the cell centres, hashed with index (X, Y, Z) and seed mix sm ^ BCC_FLIP.
#define BCC_SETUP                                                                           \
    float r_ = (x + y + z) * BCC_ROT;                                                       \
    x = r_ - x;                                                                             \
    y = r_ - y;                                                                             \
    z = r_ - z;                                                                             \
    CELL3

// OpenSimplex2 on one cubic grid: the nearest point (I, J, K) at offset d (|d_i| <= 1/2)
// and its neighbour along the axis of largest |d_i|.
GFX_INLINE float os2_grid(__constant const float* g, uint sm, int I, int J, int K, float dx,
                          float dy, float dz) {
    float ax = gfx_fabsf(dx), ay = gfx_fabsf(dy), az = gfx_fabsf(dz);
    int sx = ax >= ay && ax >= az;
    int sy = !sx && ay >= az;
    int sz = !sx && !sy;
    int ox = sx ? (dx >= 0.0f ? 1 : -1) : 0;
    int oy = sy ? (dy >= 0.0f ? 1 : -1) : 0;
    int oz = sz ? (dz >= 0.0f ? 1 : -1) : 0;
    return bcc_vertex(g, sm, I, J, K, dx, dy, dz, OS2_R2) +
           bcc_vertex(g, sm, I + ox, J + oy, K + oz, dx - (float)ox, dy - (float)oy,
                      dz - (float)oz, OS2_R2);
}

GFX_INLINE float noise_os2(NOISE_ARGS) {
    BCC_SETUP
    // grid A: the nearest integer point; grid B: the cell centre is the nearest
    int hx = fx >= 0.5f, hy = fy >= 0.5f, hz = fz >= 0.5f;
    float n = os2_grid(g, sm, X + hx, Y + hy, Z + hz, fx - (float)hx, fy - (float)hy,
                       fz - (float)hz);
    n += os2_grid(g, sm ^ BCC_FLIP, X, Y, Z, fx - 0.5f, fy - 0.5f, fz - 0.5f);
    return n * INV_BOUND_OS2;
}

// The corner across two axes that one grid may add to OpenSimplex2S: index, offset and
// squared distance.
typedef struct {
    int I, J, K;
    float dx, dy, dz, d2;
} corner3;

// OpenSimplex2S on one cubic grid, the point at fraction (fx, fy, fz) of cell (I, J, K):
// the nearest corner c and the three corners next to it; *far gets the corner across the
// two axes farthest from c (of the three corners across two axes only that one can be
// within r^2 = 3/4, and the corner across all three never is).
GFX_INLINE float os2s_grid(__constant const float* g, uint sm, int I, int J, int K, float fx,
                           float fy, float fz, corner3* far) {
    int cx = fx >= 0.5f, cy = fy >= 0.5f, cz = fz >= 0.5f;
    float dx = fx - (float)cx, dy = fy - (float)cy, dz = fz - (float)cz;
    // flipping an axis moves the corner by -+1: index +-1, offset -+1
    int ex = 1 - 2 * cx, ey = 1 - 2 * cy, ez = 1 - 2 * cz;
    int Ic = I + cx, Jc = J + cy, Kc = K + cz;
    float n = bcc_vertex(g, sm, Ic, Jc, Kc, dx, dy, dz, OS2S_R2);
    n += bcc_vertex(g, sm, Ic + ex, Jc, Kc, dx - (float)ex, dy, dz, OS2S_R2);
    n += bcc_vertex(g, sm, Ic, Jc + ey, Kc, dx, dy - (float)ey, dz, OS2S_R2);
    n += bcc_vertex(g, sm, Ic, Jc, Kc + ez, dx, dy, dz - (float)ez, OS2S_R2);
    float ax = gfx_fabsf(dx), ay = gfx_fabsf(dy), az = gfx_fabsf(dz);
    int kx = ax <= ay && ax <= az;  // the axis kept: smallest offset
    int ky = !kx && ay <= az;
    int kz = !kx && !ky;
    int mx = kx ? 0 : ex, my = ky ? 0 : ey, mz = kz ? 0 : ez;
    far->I = Ic + mx;
    far->J = Jc + my;
    far->K = Kc + mz;
    far->dx = dx - (float)mx;
    far->dy = dy - (float)my;
    far->dz = dz - (float)mz;
    far->d2 = far->dx * far->dx + far->dy * far->dy + far->dz * far->dz;
    return n;
}

GFX_INLINE float noise_os2s(NOISE_ARGS) {
    BCC_SETUP
    // grid B's cell: the one whose corner is the centre of A's cell at or below the point
    int hx = fx >= 0.5f, hy = fy >= 0.5f, hz = fz >= 0.5f;
    uint smb = sm ^ BCC_FLIP;
    corner3 fa, fb;
    float n = os2s_grid(g, sm, X, Y, Z, fx, fy, fz, &fa);
    n += os2s_grid(g, smb, X - 1 + hx, Y - 1 + hy, Z - 1 + hz, fx + 0.5f - (float)hx,
                   fy + 0.5f - (float)hy, fz + 0.5f - (float)hz, &fb);
    // the two grids' far corners are never both within the radius (their squared
    // distances sum to at least 13/8 > 2 r^2): the nearer one is all there is to add
    int a = fa.d2 <= fb.d2;
    n += bcc_vertex(g, a ? sm : smb, a ? fa.I : fb.I, a ? fa.J : fb.J, a ? fa.K : fb.K,
                    a ? fa.dx : fb.dx, a ? fa.dy : fb.dy, a ? fa.dz : fb.dz, OS2S_R2);
    return n * INV_BOUND_OS2S;
}

#endif

// Type dispatch on a compile-time constant (the 2D or 3D set of functions): the switch
// folds away once inlined.
GFX_INLINE float noise_of(const int type, NOISE_ARGS) {
    if (type == 0) return noise_value(sm, x, y, z, g, P, iP);
    if (type == 1) return noise_cubic(sm, x, y, z, g, P, iP);
    if (type == 2) return noise_perlin(sm, x, y, z, g, P, iP);
    if (type == 3) return noise_os2(sm, x, y, z, g, P, iP);
    return noise_os2s(sm, x, y, z, g, P, iP);
}

// Triangle wave of period 2 (FastNoise Lite's ping-pong).
GFX_INLINE float ping_pong(float t) {
    t -= (float)(int)(t * 0.5f) * 2.0f;
    return t < 1.0f ? t : 2.0f - t;
}

// Octave table rows: (freq x, freq y, freq z, 0, period x, period y, period z, 0) (periods 0
// without TILE).
#define OCT_LOAD(tab, o)                                                                    \
    float8 r_ = tab[o];                                                                     \
    float ofx = r_.s0, ofy = r_.s1, ofz = r_.s2;                                            \
    float4 oP = r_.s4567;                                                                   \
    float4 oiP = select((float4)(0.0f), (float4)(1.0f) / oP, oP > (float4)(0.0f));

// Fractal parameters: fp = (bounding, gain, weighted strength, ping-pong strength).
// FRACTAL_STEP(nv, sum, amp) folds octave o's noise nv into the running sum and weight
// (global memory), which octave 0 initialises.
#if FRACTAL == 0
#define FRACTAL_STEP(nv, sum, amp) sum = nv;
#else
#if FRACTAL == 1
#define FRACTAL_TERM(nv) float v = nv, w = (nv < 1.0f ? nv + 1.0f : 2.0f) * 0.5f;
#elif FRACTAL == 2
#define FRACTAL_TERM(nv) float a_ = gfx_fabsf(nv), v = 1.0f - 2.0f * a_, w = 1.0f - a_;
#else
#define FRACTAL_TERM(nv) float w = ping_pong((nv + 1.0f) * fp.w), v = (w - 0.5f) * 2.0f;
#endif
#define FRACTAL_STEP(nv, sum, amp)                                                          \
    {                                                                                       \
        FRACTAL_TERM(nv)                                                                    \
        float am = o ? amp : fp.x;                                                          \
        sum = (o ? sum : 0.0f) + v * am;                                                    \
        amp = am * lerpf(1.0f, w, fp.z) * fp.y;                                             \
    }
#endif

// POS(q, px, py, pz) sets the coordinates of element q; SUM and AMP name its running sum
// and weight.
#define FRACTAL_PASS(POS, SUM, AMP)                                                         \
    for (int o = 0; o < noct; o++) {                                                        \
        OCT_LOAD(oct, o)                                                                    \
        uint sm = gfx_hash32(seed + (uint)o);                                               \
        for (int q = s; q < e; q++) {                                                       \
            float px, py, pz;                                                               \
            POS(q, px, py, pz);                                                             \
            float nv = noise_of(NTYPE, sm, px * ofx, py * ofy, pz * ofz, g, oP, oiP);        \
            FRACTAL_STEP(nv, SUM(q), AMP(q))                                                \
        }                                                                                   \
    }

// Warp: wp = (amplitude of octave 0, gain); per warp octave k the displacement is sampled
// at the point warped so far (progressive) or at the original point (single, independent).
// WX, WY, WZ name the warped coordinates of element q (WZ reads 0 in 2D).
#define WARP_PASS(POS, WX, WY, WZ)                                                          \
    float ak = wp.x;                                                                        \
    for (int k = 0; k < nwoct; k++, ak *= wp.y) {                                           \
        OCT_LOAD(woct, k)                                                                   \
        uint smk = gfx_hash32(seed + (uint)k);                                              \
        uint sa = smk ^ WARP_MIX_X, sb = smk ^ WARP_MIX_Y;                                  \
        IF3(uint sc = smk ^ WARP_MIX_Z;)                                                    \
        for (int q = s; q < e; q++) {                                                       \
            float px, py, pz;                                                               \
            POS(q, px, py, pz);                                                             \
            float cx = k ? WX(q) : px, cy = k ? WY(q) : py, cz = k ? WZ(q) : pz;            \
            float sx = WARP == 2 ? cx : px, sy = WARP == 2 ? cy : py;                       \
            float sz = WARP == 2 ? cz : pz;                                                 \
            float lx = sx * ofx, ly = sy * ofy, lz = sz * ofz;                              \
            WX(q) = gfx_fmaf(ak, noise_of(WTYPE, sa, lx, ly, lz, g, oP, oiP), cx);          \
            WY(q) = gfx_fmaf(ak, noise_of(WTYPE, sb, lx, ly, lz, g, oP, oiP), cy);          \
            IF3(WZ(q) = gfx_fmaf(ak, noise_of(WTYPE, sc, lx, ly, lz, g, oP, oiP), cz);)     \
        }                                                                                   \
    }

// The warp (if any), then the fractal at the warped coordinates, over elements s..e-1.
#if WARP && WARP_ONLY
#define RUN(POS, WX, WY, WZ, SUM, AMP) WARP_PASS(POS, WX, WY, WZ)
#elif WARP
#define WPOS_(q, px, py, pz) px = WX_(q), py = WY_(q), pz = WZ_(q)
#define RUN(POS, WX, WY, WZ, SUM, AMP)                                                      \
    WARP_PASS(POS, WX, WY, WZ)                                                              \
    FRACTAL_PASS(WPOS_, SUM, AMP)
#else
#define RUN(POS, WX, WY, WZ, SUM, AMP) FRACTAL_PASS(POS, SUM, AMP)
#endif
// the warped coordinates' accessors, for WPOS_
#define WX_(q) wxb[q]
#define WY_(q) wyb[q]
#define WZ_(q) ZREAD(wzb, q)

#define COMMON_ARGS                                                                         \
    __constant const float* g, __constant const float8* oct, int noct, float4 fp, uint seed, \
        __constant const float8* woct, int nwoct, float2 wp

#define SCRATCH_ARGS                                                                        \
    __global float* restrict out, __global float* restrict ampb, __global float* restrict wxb, \
        __global float* restrict wyb, __global float* restrict wzb

#define OUT_(q) out[q]
#define AMP_(q) ampb[q]

// An image (D = 1) or volume of W x H x D samples: sample (i, j, k) at coordinates
// (i + 0.5, j + 0.5, k + 0.5) + origin, each work-item a run of seg samples of one row.
// ampb, wxb, wyb, wzb: a float per sample each (running weight, warped coordinates; 4-byte
// stand-ins for those a variant does not use), separate buffers so the vectoriser knows
// they do not alias.
__kernel void proc_grid(SCRATCH_ARGS, int W, int H, int D, int seg, float4 origin,
                        COMMON_ARGS) {
    int nseg = (W + seg - 1) / seg;
    int gid = get_global_id(0);
    int row = gid / nseg;
    if (row >= H * D) return;
    int s = (gid - row * nseg) * seg;
    int e = min(s + seg, W);
    int plane = row / H;
    float py_row = (float)(row - plane * H) + 0.5f + origin.y;
    float pz_row = (float)plane + 0.5f + origin.z;
    size_t base = (size_t)row * W;
    out += base;
    ampb += base;
    wxb += base;
    wyb += base;
    IF3(wzb += base;)
#define PIX(q, px, py, pz) px = (float)(q) + 0.5f + origin.x, py = py_row, pz = pz_row
    RUN(PIX, WX_, WY_, WZ_, OUT_, AMP_)
#undef PIX
}

// Arbitrary points (xs[q], ys[q], zs[q]) in coordinate units (zs unused in 2D), n of them,
// chunk per work-item; the scratch buffers as for the grid (n floats each).
__kernel void proc_points(__global const float* restrict xs, __global const float* restrict ys,
                          __global const float* restrict zs, SCRATCH_ARGS, int n, int chunk,
                          COMMON_ARGS) {
    int s = get_global_id(0) * chunk;
    if (s >= n) return;
    int e = min(s + chunk, n);
#define PTS(q, px, py, pz) px = xs[q], py = ys[q], pz = ZREAD(zs, q)
    RUN(PTS, WX_, WY_, WZ_, OUT_, AMP_)
#undef PTS
}

#if FRACTAL
// Octave o of a noise evaluated elsewhere (vals: n floats) folded into the fractal sum.
__kernel void proc_accumulate(__global float* restrict out, __global float* restrict ampb,
                              __global const float* restrict vals, int n, int chunk, int o,
                              float4 fp) {
    int s = get_global_id(0) * chunk;
    if (s >= n) return;
    int e = min(s + chunk, n);
    for (int q = s; q < e; q++) FRACTAL_STEP(vals[q], out[q], ampb[q])
}
#endif
