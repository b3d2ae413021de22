// Cellular (Worley) textures after "Cellular Textures, the light speed approach":
// one jittered feature point per grid cell, nearest-point search in neighbouring
// cells, tileable by wrapping cell indices (the article's modulo rule).
//
// Nothing is stored: the point of cell (cx, cy) comes from an integer hash of the
// (wrapped) cell index and the seed (lowbias32, Chris Wellons' "hash prospector"
// constants), so any resolution and any cell count work. gpgpu_fx.cellular_points
// repeats the same uint32/float32 arithmetic in numpy, bit for bit; FP_CONTRACT is
// off so no compiler may fuse a multiply-add the host does in two roundings.
//
// Coordinates: a sample p in cell units splits into its cell c = floor(p) and f = p - c
// (exact in float32). The point of cell c + d sits at d + o(c + d) in the frame of c,
// o in [0, 1)^2, and every distance is computed as ((float)d + o) - f, the same
// arithmetic in every search mode, so modes agree bit for bit whenever they find the
// same points.
//
// Build options (variants, not sizes): METRIC 0 euclidean (squared while searching),
// 1 manhattan, 2 chebyshev; FEATURE the search a feature needs: 0 F1 (f1), 1 F1 and F2
// (f2, f2-f1, f1+f2, f1*f2, f1/f2; which one is the kernels' fsel argument), 6 F1 and the
// nearest point's hash (cell); SEARCH 0 3x3, 1 5x5, 2 brute, 3 exact; TILE 0/1.
#pragma OPENCL FP_CONTRACT OFF
#include "common.h"

// PoCL: library calls (floor, fabs, min) and non-inlined helpers stop the loop
// vectoriser: helpers are GFX_INLINE and use common.h's builtin wrappers.
#define MINI(a, b) ((a) < (b) ? (a) : (b))
#define MAXI(a, b) ((a) > (b) ? (a) : (b))
#define MINF(a, b) ((a) < (b) ? (a) : (b))
#define MAXF(a, b) ((a) > (b) ? (a) : (b))

// u in [0, 1) from the top 24 bits (exactly representable), then o = 0.5 + j (u - 0.5):
// a point uniformly jittered within [0.5 - j/2, 0.5 + j/2) of its cell.
GFX_INLINE float unit24(uint h) { return (float)(int)(h >> 8) * 0x1p-24f; }

// Row hash: hash(cy + seed_hash); cell hash: hash(cx + row hash). The y offset uses the
// same cell hash times a golden-ratio odd constant CELL_GOLD (its top bits; a -D option).
GFX_INLINE uint row_hash(int cy, uint seedh) { return gfx_hash32((uint)cy + seedh); }
GFX_INLINE uint col_hash(int cx, uint rowh) { return gfx_hash32((uint)cx + rowh); }
GFX_INLINE float off_x(uint h, float jit) { return 0.5f + jit * (unit24(h) - 0.5f); }
GFX_INLINE float off_y(uint h, float jit) { return 0.5f + jit * (unit24(h * CELL_GOLD) - 0.5f); }

#if METRIC == 0
GFX_INLINE float metric(float dx, float dy) { return dx * dx + dy * dy; }
#elif METRIC == 1
GFX_INLINE float metric(float dx, float dy) { return gfx_fabsf(dx) + gfx_fabsf(dy); }
#else
GFX_INLINE float metric(float dx, float dy) { return MAXF(gfx_fabsf(dx), gfx_fabsf(dy)); }
#endif

// Keep the two smallest distances without branches: f2 = min(f2, max(f1, d)).
#define CONSIDER(d, f1, f2) { float d_ = (d); f2 = MINF(f2, MAXF(f1, d_)); f1 = MINF(f1, d_); }
// The cell-value feature also keeps the hash of the nearest point (first found on ties).
#if FEATURE == 6
#define CONSIDER_H(d, h, f1, f2, h1)                                                     \
    { float dh_ = (d); h1 = dh_ < f1 ? (h) : h1; CONSIDER(dh_, f1, f2) }
#else
#define CONSIDER_H(d, h, f1, f2, h1) CONSIDER(d, f1, f2)
#endif

// Exact modulo for the rare paths (ring search, brute force); the vectorised 3x3/5x5 path
// uses wrap_near, two conditional steps (exact for x in [-2n, 3n)).
GFX_INLINE int wrap_mod(int x, int n) { int m = x % n; return m < 0 ? m + n : m; }
GFX_INLINE int wrap_near(int x, int n) {
    x += x < 0 ? n : 0;  x += x < 0 ? n : 0;
    x -= x >= n ? n : 0; x -= x >= n ? n : 0;
    return x;
}
#if TILE
#define WRAP_NEAR(x, n) wrap_near((x), (n))
#define WRAP_MOD(x, n) wrap_mod((x), (n))
#else
#define WRAP_NEAR(x, n) (x)
#define WRAP_MOD(x, n) (x)
#endif

// Lower bound of the distance from (fx, fy) to any point of cell offset (dcx, dcy): the
// points lie in [omin, omax]^2 of their cell (the exact extremes of o, passed by the host),
// and rounding is monotone, so no point of the cell can compute a smaller distance.
GFX_INLINE float cell_bound(int dcx, int dcy, float fx, float fy, float omin, float omax) {
    float gx = MAXF(MAXF(((float)dcx + omin) - fx, fx - ((float)dcx + omax)), 0.0f);
    float gy = MAXF(MAXF(((float)dcy + omin) - fy, fy - ((float)dcy + omax)), 0.0f);
    return metric(gx, gy);
}

// Lower bound for a whole ring r (cells with max(|dcx|, |dcy|) == r): its nearest side.
GFX_INLINE float ring_bound(int r, float fx, float fy, float omin, float omax) {
    float g = MINF(MINF(((float)r + omin) - fx, fx - ((float)(-r) + omax)),
                   MINF(((float)r + omin) - fy, fy - ((float)(-r) + omax)));
    g = MAXF(g, 0.0f);
    return metric(g, 0.0f);
}

#if SEARCH == 1
#define RAD 2
#else
#define RAD 1
#endif

// The fixed (2 RAD + 1)^2 neighbourhood, branch-free so the per-work-item loop vectorises.
GFX_INLINE float2 search_box(int ci, int cj, float fx, float fy, int ncx, int ncy, uint seedh,
                             float jit, uint* hp) {
    float f1 = INFINITY, f2 = INFINITY;
    uint h1 = 0;
    int cxs[2 * RAD + 1];
    // fully unrolled: LLVM vectorises only innermost loops, which must be the sample loop
#pragma unroll
    for (int k = 0; k < 2 * RAD + 1; k++) cxs[k] = WRAP_NEAR(ci + k - RAD, ncx);
#pragma unroll
    for (int dj = -RAD; dj <= RAD; dj++) {
        uint rh = row_hash(WRAP_NEAR(cj + dj, ncy), seedh);
#pragma unroll
        for (int di = -RAD; di <= RAD; di++) {
            uint h = col_hash(cxs[di + RAD], rh);
            float dx = ((float)di + off_x(h, jit)) - fx;
            float dy = ((float)dj + off_y(h, jit)) - fy;
            CONSIDER_H(metric(dx, dy), h, f1, f2, h1);
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

// Every point of the domain (plus a 3-cell margin that holds every point a sample's F2
// can come from; see gpgpu_fx/effects/cellular.py): the article's O(n m) baseline.
GFX_INLINE float2 search_brute(int ci, int cj, float fx, float fy, int ncx, int ncy, uint seedh,
                               float jit, uint* hp) {
    float f1 = INFINITY, f2 = INFINITY;
    uint h1 = 0;
    int x0 = MINI(ci, 0) - 3, x1 = MAXI(ci, ncx - 1) + 3;
    int y0 = MINI(cj, 0) - 3, y1 = MAXI(cj, ncy - 1) + 3;
    for (int y = y0; y <= y1; y++) {
        uint rh = row_hash(WRAP_MOD(y, ncy), seedh);
        for (int x = x0; x <= x1; x++) {
            uint h = col_hash(WRAP_MOD(x, ncx), rh);
            float dx = ((float)(x - ci) + off_x(h, jit)) - fx;
            float dy = ((float)(y - cj) + off_y(h, jit)) - fy;
            CONSIDER_H(metric(dx, dy), h, f1, f2, h1);
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

#if FEATURE == 0 || FEATURE == 6
#define TARGET(f1, f2) (f1)
#else
#define TARGET(f1, f2) (f2)
#endif

// Exact search, second pass: rings r = 2, 3, ... while the ring's nearest side is closer
// than the current F2 (F1 for feature f1), each ring cell only when its square is.
// Terminates: with jitter <= 1, F2 < 1.81 (euclidean), 2.5 (manhattan), 1.5 (chebyshev),
// so r <= 3 always; the cap only guards against bad input.
GFX_INLINE float2 search_rings(float2 f, int ci, int cj, float fx, float fy, int ncx, int ncy,
                               uint seedh, float jit, float omin, float omax, uint* hp) {
    float f1 = f.x, f2 = f.y;
    uint h1 = *hp;
    for (int r = 2; r <= 8; r++) {
        if (ring_bound(r, fx, fy, omin, omax) >= TARGET(f1, f2)) break;
        for (int dj = -r; dj <= r; dj++) {
            int step = (dj == -r || dj == r) ? 1 : 2 * r;  // full top/bottom rows, else sides
            for (int di = -r; di <= r; di += step) {
                if (cell_bound(di, dj, fx, fy, omin, omax) >= TARGET(f1, f2)) continue;
                uint h = col_hash(WRAP_MOD(ci + di, ncx), row_hash(WRAP_MOD(cj + dj, ncy), seedh));
                float d = metric(((float)di + off_x(h, jit)) - fx, ((float)dj + off_y(h, jit)) - fy);
                CONSIDER_H(d, h, f1, f2, h1);
            }
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

// A cell's random value in [-1, 1) from its point hash (gpgpu_fx._noise_tables.cell_value).
GFX_INLINE float cell_value(uint h) {
    return (float)(int)(gfx_hash32(h ^ CELL_GOLD) >> 8) * 0x1p-23f - 1.0f;
}

// The feature: FEATURE 0 f1, 6 the nearest cell's value; FEATURE 1: fsel 1 f2, 2 f2 - f1,
// 3 f1 + f2, 4 f1 f2, 5 f1 / f2 (a kernel argument, so these five share one build).
GFX_INLINE float feature_of(float2 f, uint h1, int fsel) {
#if METRIC == 0
    float f1 = gfx_sqrt(f.x), f2 = gfx_sqrt(f.y);
#else
    float f1 = f.x, f2 = f.y;
#endif
#if FEATURE == 0
    return f1;
#elif FEATURE == 6
    return cell_value(h1);
#else
    float v = f2;
    v = fsel == 2 ? f2 - f1 : v;
    v = fsel == 3 ? f1 + f2 : v;
    v = fsel == 4 ? f1 * f2 : v;
    v = fsel == 5 ? (f2 > 0.0f ? f1 / f2 : 0.0f) : v;
    return v;
#endif
}

// Split a sample into cell and fraction; tileable textures wrap the cell (exactly, so a
// sample and its copy one period away give bit-identical values).
#define SPLIT(px, py, ci, cj, fx, fy)                            \
    float fl_x = gfx_floorf(px), fl_y = gfx_floorf(py);                     \
    int ci = (int)fl_x, cj = (int)fl_y;                           \
    float fx = (px) - fl_x, fy = (py) - fl_y;                     \
    ci = WRAP_MOD_SAMPLE(ci, ncx); cj = WRAP_MOD_SAMPLE(cj, ncy);

// Sample positions of the grid kernel: the pixel centre (i + 0.5) * cells / size.
#define GRID_X(i) (((float)(i) + 0.5f) * sx)
#define GRID_Y(j) (((float)(j) + 0.5f) * sy)

#if SEARCH == 2
#define SEARCH_FIRST(ci, cj, fx, fy, hp) search_brute(ci, cj, fx, fy, ncx, ncy, seedh, jit, hp)
#else
#define SEARCH_FIRST(ci, cj, fx, fy, hp) search_box(ci, cj, fx, fy, ncx, ncy, seedh, jit, hp)
#endif

// One body for both sample sources: POS(k) gives the sample position of element k.
// Pass 1 (vectorised): the fixed neighbourhood, then the feature.
// Pass 2 (exact only, scalar): the ring search, only for samples whose ring 2 may hold a
// closer point.
#if SEARCH == 3
// Pass 1 writes the feature of every sample whose ring 2 cannot hold a closer point; for
// the others (a small share at full jitter, more for manhattan F2) it keeps f1
// in out and f2 in scratch with the sign bit set as the flag (f2 >= 0, and the sign bit
// also marks +0); a chunk without flags skips pass 2. Separate scalar stores: float2
// stores stop the vectoriser.
#define BODY(POS_X, POS_Y)                                                        \
    int any = 0;                                                                  \
    for (int k = s; k < e; k++) {                                                 \
        float px = POS_X(k), py = POS_Y(k);                                       \
        SPLIT(px, py, ci, cj, fx, fy)                                             \
        uint h1 = 0;                                                              \
        float2 f = SEARCH_FIRST(ci, cj, fx, fy, &h1);                             \
        int need = ring_bound(2, fx, fy, omin, omax) < TARGET(f.x, f.y);          \
        any |= need;                                                              \
        out[base + k] = need ? f.x : feature_of(f, h1, fsel);                           \
        scratch[base + k] = need ? -f.y : f.y;                                    \
    }                                                                             \
    if (any) for (int k = s; k < e; k++) {                                        \
        if (as_int(scratch[base + k]) >= 0) continue;                             \
        float px = POS_X(k), py = POS_Y(k);                                       \
        SPLIT(px, py, ci, cj, fx, fy)                                             \
        uint h1 = 0;                                                              \
        float2 f = (float2)(out[base + k], -scratch[base + k]);                   \
        if (FEATURE == 6) f = SEARCH_FIRST(ci, cj, fx, fy, &h1);                  \
        f = search_rings(f, ci, cj, fx, fy, ncx, ncy, seedh, jit, omin, omax, &h1); \
        out[base + k] = feature_of(f, h1, fsel);                                        \
    }
#else
#define BODY(POS_X, POS_Y)                                                        \
    for (int k = s; k < e; k++) {                                                 \
        float px = POS_X(k), py = POS_Y(k);                                       \
        SPLIT(px, py, ci, cj, fx, fy)                                             \
        uint h1 = 0;                                                              \
        float2 f = SEARCH_FIRST(ci, cj, fx, fy, &h1);                             \
        out[base + k] = feature_of(f, h1, fsel);                                        \
    }
#endif

// What every search needs of the cell lattice, filled by the host field by field
// (gpgpu_fx/effects/cellular.py, CELL_FIELDS): cells per axis (ncz = 1 in 2D), the seed's
// hash, the jitter and the feature points' offset range, the feature to return.
typedef struct {
    int ncx, ncy, ncz;
    uint seedh;
    float jit, omin, omax;
    int fsel;
} CellParams;
#define CELL_FIELDS(C) \
    const int ncx = C.ncx, ncy = C.ncy, ncz = C.ncz, fsel = C.fsel; \
    const uint seedh = C.seedh; \
    const float jit = C.jit, omin = C.omin, omax = C.omax; \
    (void)ncz

// Grid samples: pixel (j, i) of a W x H texture. Work-item (seg, j) covers columns
// [seg * chunk, min(W, (seg + 1) * chunk)) of row j. scratch: 1 float per pixel (exact).
#define WRAP_MOD_SAMPLE(x, n) WRAP_NEAR(x, n)
__kernel void cellular_grid(__global float* restrict out, __global float* restrict scratch_all,
                            int w, int h, int chunk, float sx, float sy, CellParams C) {
    CELL_FIELDS(C);
    int j = get_global_id(1);
    int s = get_global_id(0) * chunk;
    if (j >= h || s >= w) return;
    int e = MINI(s + chunk, w);
    int base = j * w;
    __global float* scratch = scratch_all;
    float py_row = GRID_Y(j);
#define ROW_Y(k) py_row
    BODY(GRID_X, ROW_Y)
#undef ROW_Y
}
#undef WRAP_MOD_SAMPLE

// Arbitrary samples: n (x, y) pairs in cell units (for tests and point queries).
// Tileable: any position wraps exactly; otherwise cells are unbounded integers. ncz is
// unused here (the 3D kernel takes the same record, so the host launches both alike).
#define WRAP_MOD_SAMPLE(x, n) WRAP_MOD(x, n)
__kernel void cellular_points_eval(__global const float* restrict pos,
                                   __global float* restrict out,
                                   __global float* restrict scratch, int n, int chunk,
                                   CellParams C) {
    CELL_FIELDS(C);
    int s = get_global_id(0) * chunk;
    if (s >= n) return;
    int e = MINI(s + chunk, n);
    int base = 0;
#define PX(k) pos[2 * (k)]
#define PY(k) pos[2 * (k) + 1]
    BODY(PX, PY)
#undef PX
#undef PY
}
#undef WRAP_MOD_SAMPLE

// The feature point offsets o(c) of every cell, row-major (c_y * ncx + c_x), to check
// the host's numpy hash bit for bit.
__kernel void cellular_offsets(__global float* restrict out, int ncx, int ncy, uint seedh,
                               float jit) {
    int i = get_global_id(0), j = get_global_id(1);
    if (i >= ncx || j >= ncy) return;
    uint hh = col_hash(i, row_hash(j, seedh));
    out[2 * (j * ncx + i)] = off_x(hh, jit);
    out[2 * (j * ncx + i) + 1] = off_y(hh, jit);
}

// The article's normalise step: (v - lo) / (hi - lo) with lo/hi from the bounds
// reduction (read on the device, no host round trip); a constant texture gives 0.
__kernel void cellular_normalize(__global float* restrict v, __global const float* restrict lo,
                                 __global const float* restrict hi, int n, int chunk) {
    int s = get_global_id(0) * chunk;
    int e = MINI(s + chunk, n);
    float l = lo[0], range = hi[0] - lo[0];
    if (range > 0.0f) {
        for (int k = s; k < e; k++) v[k] = (v[k] - l) / range;
    } else {
        for (int k = s; k < e; k++) v[k] = 0.0f;
    }
}

// -- 3D cellular ---------------------------------------------------------------------------
// The point of cell (cx, cy, cz) comes from h = hash(cx + hash(cy + hash(cz + seed hash))):
// offsets off_x(h), off_y(h) and, for z, the same from hash(h). The same two passes as 2D:
// the fixed (2 RAD + 1)^3 box, then (exact) shells r = 2, 3, ... while a shell can hold a
// closer point.
GFX_INLINE uint cell_hash3(int cx, int cy, int cz, uint seedh) {
    return gfx_hash32((uint)cx + gfx_hash32((uint)cy + gfx_hash32((uint)cz + seedh)));
}
GFX_INLINE float off_z(uint h, float jit) { return 0.5f + jit * (unit24(gfx_hash32(h)) - 0.5f); }

#if METRIC == 0
GFX_INLINE float metric3(float dx, float dy, float dz) { return dx * dx + dy * dy + dz * dz; }
#elif METRIC == 1
GFX_INLINE float metric3(float dx, float dy, float dz) {
    return gfx_fabsf(dx) + gfx_fabsf(dy) + gfx_fabsf(dz);
}
#else
GFX_INLINE float metric3(float dx, float dy, float dz) {
    return MAXF(MAXF(gfx_fabsf(dx), gfx_fabsf(dy)), gfx_fabsf(dz));
}
#endif

#define DIST3(h, di, dj, dk)                                                            \
    metric3(((float)(di) + off_x(h, jit)) - fx, ((float)(dj) + off_y(h, jit)) - fy,     \
            ((float)(dk) + off_z(h, jit)) - fz)

GFX_INLINE float2 search3_box(int ci, int cj, int ck, float fx, float fy, float fz, int ncx,
                              int ncy, int ncz, uint seedh, float jit, uint* hp) {
    float f1 = INFINITY, f2 = INFINITY;
    uint h1 = 0;
#pragma unroll
    for (int dk = -RAD; dk <= RAD; dk++) {
        uint zh = gfx_hash32((uint)WRAP_NEAR(ck + dk, ncz) + seedh);
#pragma unroll
        for (int dj = -RAD; dj <= RAD; dj++) {
            uint yh = gfx_hash32((uint)WRAP_NEAR(cj + dj, ncy) + zh);
#pragma unroll
            for (int di = -RAD; di <= RAD; di++) {
                uint h = gfx_hash32((uint)WRAP_NEAR(ci + di, ncx) + yh);
                CONSIDER_H(DIST3(h, di, dj, dk), h, f1, f2, h1);
            }
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

// Every point of the domain plus a 4-cell margin (manhattan F2 in 3D can come from ring 4).
GFX_INLINE float2 search3_brute(int ci, int cj, int ck, float fx, float fy, float fz, int ncx,
                                int ncy, int ncz, uint seedh, float jit, uint* hp) {
    float f1 = INFINITY, f2 = INFINITY;
    uint h1 = 0;
    for (int z = MINI(ck, 0) - 4; z <= MAXI(ck, ncz - 1) + 4; z++) {
        uint zh = gfx_hash32((uint)WRAP_MOD(z, ncz) + seedh);
        for (int y = MINI(cj, 0) - 4; y <= MAXI(cj, ncy - 1) + 4; y++) {
            uint yh = gfx_hash32((uint)WRAP_MOD(y, ncy) + zh);
            for (int x = MINI(ci, 0) - 4; x <= MAXI(ci, ncx - 1) + 4; x++) {
                uint h = gfx_hash32((uint)WRAP_MOD(x, ncx) + yh);
                CONSIDER_H(DIST3(h, x - ci, y - cj, z - ck), h, f1, f2, h1);
            }
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

// Lower bounds, as in 2D: per axis the gap from the sample to the cell's [omin, omax] box.
GFX_INLINE float axis_gap(int d, float f, float omin, float omax) {
    return MAXF(MAXF(((float)d + omin) - f, f - ((float)d + omax)), 0.0f);
}
GFX_INLINE float cell_bound3(int di, int dj, int dk, float fx, float fy, float fz, float omin,
                             float omax) {
    return metric3(axis_gap(di, fx, omin, omax), axis_gap(dj, fy, omin, omax),
                   axis_gap(dk, fz, omin, omax));
}
// Shell r (max(|di|, |dj|, |dk|) == r): its nearest face.
GFX_INLINE float shell_bound(int r, float fx, float fy, float fz, float omin, float omax) {
    float g = MINF(MINF(((float)r + omin) - fx, fx - ((float)(-r) + omax)),
                   MINF(((float)r + omin) - fy, fy - ((float)(-r) + omax)));
    g = MINF(g, MINF(((float)r + omin) - fz, fz - ((float)(-r) + omax)));
    return metric3(MAXF(g, 0.0f), 0.0f, 0.0f);
}

GFX_INLINE float2 search3_shells(float2 f, int ci, int cj, int ck, float fx, float fy, float fz,
                                 int ncx, int ncy, int ncz, uint seedh, float jit, float omin,
                                 float omax, uint* hp) {
    float f1 = f.x, f2 = f.y;
    uint h1 = *hp;
    for (int r = 2; r <= 8; r++) {
        if (shell_bound(r, fx, fy, fz, omin, omax) >= TARGET(f1, f2)) break;
        for (int dk = -r; dk <= r; dk++) {
            for (int dj = -r; dj <= r; dj++) {
                int face = dk == -r || dk == r || dj == -r || dj == r;
                int step = face ? 1 : 2 * r;  // faces in full, else the two x ends
                for (int di = -r; di <= r; di += step) {
                    if (cell_bound3(di, dj, dk, fx, fy, fz, omin, omax) >= TARGET(f1, f2))
                        continue;
                    uint h = cell_hash3(WRAP_MOD(ci + di, ncx), WRAP_MOD(cj + dj, ncy),
                                        WRAP_MOD(ck + dk, ncz), seedh);
                    CONSIDER_H(DIST3(h, di, dj, dk), h, f1, f2, h1);
                }
            }
        }
    }
    *hp = h1;
    return (float2)(f1, f2);
}

#if SEARCH == 2
#define SEARCH3_FIRST(hp) search3_brute(ci, cj, ck, fx, fy, fz, ncx, ncy, ncz, seedh, jit, hp)
#else
#define SEARCH3_FIRST(hp) search3_box(ci, cj, ck, fx, fy, fz, ncx, ncy, ncz, seedh, jit, hp)
#endif

#define SPLIT3                                                                          \
    float px = pos[3 * k], py = pos[3 * k + 1], pz = pos[3 * k + 2];                    \
    float flx = gfx_floorf(px), fly = gfx_floorf(py), flz = gfx_floorf(pz);             \
    int ci = WRAP_MOD((int)flx, ncx), cj = WRAP_MOD((int)fly, ncy);                     \
    int ck = WRAP_MOD((int)flz, ncz);                                                   \
    float fx = px - flx, fy = py - fly, fz = pz - flz;

// n samples (x, y, z) in cell units; scratch: 1 float per sample (exact search).
__kernel void cellular3_points_eval(__global const float* restrict pos,
                                    __global float* restrict out,
                                    __global float* restrict scratch, int n, int chunk,
                                    CellParams C) {
    CELL_FIELDS(C);
    int s = get_global_id(0) * chunk;
    if (s >= n) return;
    int e = MINI(s + chunk, n);
#if SEARCH == 3
    int any = 0;
    for (int k = s; k < e; k++) {
        SPLIT3
        uint h1 = 0;
        float2 f = SEARCH3_FIRST(&h1);
        int need = shell_bound(2, fx, fy, fz, omin, omax) < TARGET(f.x, f.y);
        any |= need;
        out[k] = need ? f.x : feature_of(f, h1, fsel);
        scratch[k] = need ? -f.y : f.y;
    }
    if (any) for (int k = s; k < e; k++) {
        if (as_int(scratch[k]) >= 0) continue;
        SPLIT3
        uint h1 = 0;
        float2 f = (float2)(out[k], -scratch[k]);
        if (FEATURE == 6) f = SEARCH3_FIRST(&h1);
        f = search3_shells(f, ci, cj, ck, fx, fy, fz, ncx, ncy, ncz, seedh, jit, omin, omax, &h1);
        out[k] = feature_of(f, h1, fsel);
    }
#else
    for (int k = s; k < e; k++) {
        SPLIT3
        uint h1 = 0;
        float2 f = SEARCH3_FIRST(&h1);
        out[k] = feature_of(f, h1, fsel);
    }
#endif
}
