// Morphological antialiasing (MLAA), after A. Reshetov, "Morphological Antialiasing"
// (HPG 2009) and Intel's "MLAA: Efficiently Moving Antialiasing from the GPU to the CPU"
// (2011).
//
// Passes (all on plain buffers, sizes as arguments):
//   mlaa_edges       discontinuity flags in compact form, one byte per pixel: bit 0 (H) =
//                    differs from the bottom neighbour, bit 1 (V) = from the right one (the
//                    article keeps the same two bits in alpha; a byte plane keeps the input
//                    read-only), and the 8-bit luma plane the refinement reads.
//   mlaa_weights     the horizontal pass: each work-item walks one edge line (between rows
//                    y and y+1), finds runs of H flags, classifies their ends by the
//                    crossing V edges into L / Z / U shapes and writes each pixel's
//                    trapezoid area. Rows without a discontinuity cost a scan of their
//                    flags, four at a time.
//   mlaa_transpose   flags (H/V swapped) to the transposed layout, so the
//                    vertical pass is mlaa_weights on the transposed image (the article's
//                    transposing optimisation); its writes land transposed back.
//   mlaa_blend       every pixel mixes with its four neighbours by the four weights.
//   mlaa_show        the article's "show found edges" debug view.
//
// Build options: -DPIX=0 packed RGBA8 (one uint per pixel), 1 interleaved 8-bit with `ch`
// channels, 2 interleaved float32 with `ch` channels, 3 interleaved half (moved with
// vload_half / vstore_half, float arithmetic: PoCL has no cl_khr_fp16, see docs/pocl.md). -DEDGES=0 colour, 1 luma, 2 depth.
#include "common.h"

#define FLAG_H 1u
#define FLAG_V 2u

// min / max / clamp as plain selects: on PoCL the built-ins are library calls (see
// docs/pocl.md#library-calls), a call per use in the per-run code
#define MINV(a, b) ((a) < (b) ? (a) : (b))
#define MAXV(a, b) ((a) > (b) ? (a) : (b))
#define CLAMPV(v, lo, hi) MINV(MAXV((v), (lo)), (hi))

// ---- pixel access -------------------------------------------------------------------
// Colours are compared on the 0-255 display scale: 8-bit values as they are, float values
// times 255 (1.0 displays as 255; nothing is clipped, so HDR values keep their edges).
// CH (PIX 1 and 2) is the channel count, a layout like PIX rather than a size: fixed at
// build time it lets the loops unroll and vectorise (a runtime count cost 5x).
#if PIX == 0
#undef CH
#define CH 4
typedef int4 colT;
GFX_INLINE colT load_col(__global const uint* src, int i) {
    uint p = src[i];
    return (int4)((int)(p & 255u), (int)((p >> 8) & 255u), (int)((p >> 16) & 255u), (int)(p >> 24));
}
#define SRC_T uint
#else
#if PIX == 1
typedef int4 colT;
#define SRC_T uchar
#define CV(v) ((int)(v))
#define VAL_T int
#else
typedef float4 colT;
#define CV(v) (v)
#define VAL_T float
#if PIX == 3
#define SRC_T half
#else
#define SRC_T float
#endif
#endif
// element access: half data only through vload_half / vstore_half
#if PIX == 3
#define LD(p, i) vload_half((i), (p))
#define ST(p, i, v) vstore_half((v), (i), (p))
#else
#define LD(p, i) ((p)[i])
#define ST(p, i, v) ((p)[i] = (v))
#endif
GFX_INLINE colT load_col(__global const SRC_T* src, int i) {
    int b = i * CH;
#if CH >= 3
    return (colT)(CV(LD(src, b)), CV(LD(src, b + 1)), CV(LD(src, b + 2)), CH > 3 ? CV(LD(src, b + 3)) : CV(0));
#elif CH == 2
    return (colT)(CV(LD(src, b)), CV(LD(src, b)), CV(LD(src, b)), CV(LD(src, b + 1)));
#else
    return (colT)(CV(LD(src, b)), CV(LD(src, b)), CV(LD(src, b)), CV(0));
#endif
}
#endif

// Comparisons as 0/1 ints combined with | (no short-circuit branches in the loops).
#if PIX >= 2
// BT.601 luma on the natural scale, float images (DIFF_GE brings it to 0-255)
#define LUMA(c) (0.299f * (c).x + 0.587f * (c).y + 0.114f * (c).z)
// (no fabs/fmin/clamp calls in per-pixel code: on PoCL they are library calls that
// stop the vectoriser, like abs; plain compares and selects vectorise)
GFX_INLINE uchar luma8f(float y) {
    float v = y * 255.0f + 0.5f;
    v = v < 0.0f ? 0.0f : (v > 255.0f ? 255.0f : v);
    return (uchar)(int)v;
}
#define LUMA8(c) luma8f(LUMA(c))
#define DIFF_GE(a, b, t) (((((a) - (b)) * 255.0f >= (t)) | (((b) - (a)) * 255.0f >= (t))) ? 1 : 0)
#else
// BT.601 luma in 8.8 fixed point (77 + 150 + 29 = 256): integer arithmetic only
#define LUMA(c) ((77 * (c).x + 150 * (c).y + 29 * (c).z + 128) >> 8)
#define LUMA8(c) ((uchar)LUMA(c))
#define DIFF_GE(a, b, t) ((((float)((a) - (b)) >= (t)) | ((float)((b) - (a)) >= (t))) ? 1 : 0)
#endif

#if EDGES == 0
// the article's rule: some RGB component differs by at least `threshold`
#define EDGE(a, b, za, zb) (DIFF_GE((a).x, (b).x, thr) | DIFF_GE((a).y, (b).y, thr) | DIFF_GE((a).z, (b).z, thr))
#elif EDGES == 1
#define EDGE(a, b, za, zb) DIFF_GE(LUMA(a), LUMA(b), thr)
#else
// depth: relative difference; background (0, inf, NaN) differs from geometry, not from
// other background
GFX_INLINE int depth_edge(float a, float b, float rel) {
    int fa = ((a > 0.0f) & (a < INFINITY)) ? 1 : 0, fb = ((b > 0.0f) & (b < INFINITY)) ? 1 : 0;
    float d = a - b, m = a < b ? a : b;
    int geo = ((d > rel * m) | (-d > rel * m)) ? 1 : 0;
    return (fa & fb & geo) | (fa ^ fb);
}
#define EDGE(a, b, za, zb) depth_edge(za, zb, rel)
#endif

// |d| >= t without abs() (see mlaa_edges)
#define IGE(d, t) ((((d) >= (t)) | ((d) <= -(t))) ? 1 : 0)

#if PIX == 0 && EDGES == 2
// packed RGBA8 colour (luma only, for the refinement) with float depth edges
GFX_INLINE void edge_depth_rgba8(__global const uint* restrict src, __global const float* restrict depth,
                             __global uchar* restrict fl, __global uchar* restrict lu,
                             __global uint* restrict wts, int i, int ro, int bo, float rel) {
    uint c = src[i];
    int lc = (77 * (int)(c & 255u) + 150 * (int)((c >> 8) & 255u) + 29 * (int)((c >> 16) & 255u) + 128) >> 8;
    float z = depth[i], zr = depth[i + ro], zb = depth[i + bo];
    int ev = depth_edge(z, zr, rel), eh = depth_edge(z, zb, rel);
    fl[i] = (uchar)((ev << 1) | eh);
    lu[i] = (uchar)lc;
    wts[i] = 0u;
}
#endif

#if PIX == 0 && EDGES != 2
GFX_INLINE void edge_rgba8(__global const uint* restrict src, __global uchar* restrict fl,
                       __global uchar* restrict lu, __global uint* restrict wts,
                       int i, int ro, int bo, int t) {
    uint c = src[i], r = src[i + ro], b = src[i + bo];
    int cr = (int)(c & 255u), cg = (int)((c >> 8) & 255u), cb = (int)((c >> 16) & 255u);
    int rr = (int)(r & 255u), rg = (int)((r >> 8) & 255u), rb = (int)((r >> 16) & 255u);
    int br = (int)(b & 255u), bg = (int)((b >> 8) & 255u), bb = (int)((b >> 16) & 255u);
    int lc = (77 * cr + 150 * cg + 29 * cb + 128) >> 8;
#if EDGES == 0
    int ev = IGE(cr - rr, t) | IGE(cg - rg, t) | IGE(cb - rb, t);
    int eh = IGE(cr - br, t) | IGE(cg - bg, t) | IGE(cb - bb, t);
#else
    int lr = (77 * rr + 150 * rg + 29 * rb + 128) >> 8;
    int lb = (77 * br + 150 * bg + 29 * bb + 128) >> 8;
    int ev = IGE(lc - lr, t), eh = IGE(lc - lb, t);
#endif
    fl[i] = (uchar)((ev << 1) | eh);
    lu[i] = (uchar)lc;
    wts[i] = 0u;
}
#endif

#if PIX != 0
// any other layout: 8-bit or float with 1-4 channels (a neighbour offset of 0 compares the
// pixel with itself: no discontinuity, and no branch in the loop)
GFX_INLINE void edge_any(__global const SRC_T* restrict src, __global const float* restrict depth,
                     __global uchar* restrict fl, __global uchar* restrict lu,
                     __global uint* restrict wts, int i, int ro, int bo, float thr, float rel) {
    colT c = load_col(src, i), cr = load_col(src, i + ro), cb = load_col(src, i + bo);
    float z = 0.0f, zr = 0.0f, zb = 0.0f;
#if EDGES == 2
    z = depth[i]; zr = depth[i + ro]; zb = depth[i + bo];
#endif
    uint f = ((uint)EDGE(c, cr, z, zr) << 1) | (uint)EDGE(c, cb, z, zb);
    fl[i] = (uchar)f;
    lu[i] = LUMA8(c);
    wts[i] = 0u;
}
#endif

// One work-item per row. fl: the flags (bits 0-1), lu: the pixel's 8-bit luma (for the
// refinement), one byte each per pixel. The packed weight plane (four bytes per pixel)
// is zeroed here too, so the blending passes only write where a shape is.
// The pixel below the last row is the pixel itself (no discontinuity with itself).
__kernel void mlaa_edges(__global const SRC_T* restrict src, __global const float* restrict depth,
                         __global uchar* restrict fl, __global uchar* restrict lu,
                         __global uint* restrict wts, int w, int h, float thr, float rel) {
    int y = get_global_id(0);
    GFX_GUARD(y, h);
    int row = y * w;
    int bo = (y + 1 < h) ? w : 0;
#if PIX == 0 && EDGES != 2
    // packed RGBA8: integer arithmetic only, in a branch-free loop PoCL vectorises (no
    // abs(), a library call there: docs/pocl.md#library-calls; the last column runs apart
    // for the same reason)
    int t = (int)ceil(thr);
    for (int x = 0; x < w - 1; x++) edge_rgba8(src, fl, lu, wts, row + x, 1, bo, t);
    edge_rgba8(src, fl, lu, wts, row + w - 1, 0, bo, t);
#elif PIX == 0
    for (int x = 0; x < w - 1; x++) edge_depth_rgba8(src, depth, fl, lu, wts, row + x, 1, bo, rel);
    edge_depth_rgba8(src, depth, fl, lu, wts, row + w - 1, 0, bo, rel);
#else
    for (int x = 0; x < w - 1; x++) edge_any(src, depth, fl, lu, wts, row + x, 1, bo, thr, rel);
    edge_any(src, depth, fl, lu, wts, row + w - 1, 0, bo, thr, rel);
#endif
}

// ---- shapes and areas (the part the numpy reference mirrors) -------------------------
// Coordinates along the edge line: pixel column x spans [x, x + 1]. A run covers
// [x0, x1 + 1]. h is the height of the reconstructed silhouette above the edge line
// (toward the line's first row, in pixels); its ends sit at the midpoints of the crossing
// edges (+-0.5) or on the line (0) where there is none. Area above the line (h > 0) lies
// in the first-row pixel and takes the second row's colour, area below in the second-row
// pixel and takes the first row's colour (Reshetov 2009).

// Integral of the segment (a, ha)-(b, hb) over [x, x + 1], added to pos or neg.
GFX_INLINE void seg_area(float a, float ha, float b, float hb, float x, float* pos, float* neg) {
    float lo = MAXV(a, x), hi = MINV(b, x + 1.0f);
    if (!(hi > lo)) return;
    float s = (hb - ha) / (b - a);
    float h0 = ha + s * (lo - a), h1 = ha + s * (hi - a);
    float ar = 0.5f * (h0 + h1) * (hi - lo);
    if (ha + hb > 0.0f) *pos += ar; else *neg -= ar;
}

// Trapezoid areas of pixel column x for the shape [x0, x1] with end heights hl, hr.
// Both ends crossing (Z or U): two L's meeting on the line at the midpoint. One end: an
// L from that end's midpoint to the far end of the run.
GFX_INLINE float2 shape_area(float x, float x0, float x1, float hl, float hr) {
    float pos = 0.0f, neg = 0.0f;
    float a = x0, b = x1 + 1.0f;
    if (hl != 0.0f && hr != 0.0f) {
        float m = 0.5f * (a + b);
        seg_area(a, hl, m, 0.0f, x, &pos, &neg);
        seg_area(m, 0.0f, b, hr, x, &pos, &neg);
    } else if (hl != 0.0f) {
        seg_area(a, hl, b, 0.0f, x, &pos, &neg);
    } else if (hr != 0.0f) {
        seg_area(a, 0.0f, b, hr, x, &pos, &neg);
    }
    return (float2)(pos, neg);
}

GFX_INLINE uchar q255(float a) { return (uchar)(int)(a * 255.0f + 0.5f); }

// Height of a run end from its crossing edges: +0.5 when only the first line's pixel
// beyond the end differs (the silhouette steps toward the first line), -0.5 when only
// the second line's does, 0 for none or both (a T-junction or crossing keeps the edge
// straight).
//
// Stitching refinement (refine != 0): the article adjusts the connection point around
// the stitch between consecutive L's from the colours there. Here the step height is
// scaled by how much of its own line's colour the pixel at the stitch holds: with luma
// la of the run's end pixel on the stepping line, lb of the pixel across the edge and lt
// of the stepping line's pixel at the middle of the run (its colour away from the
// stitch), s = (la - lb) / (lt - lb) in [0, 1] and the height becomes 0.5 s. Binary
// (aliased) steps have la = lt and keep 0.5; a step whose end pixel is already a mix
// (antialiased input) is blended that much less, so it is not softened twice.
GFX_INLINE float end_height(uint up, uint dn, int refine, int la, int lb, int lt) {
    if (up == dn) return 0.0f;
    float hgt = 0.5f;
    if (refine && lt != lb) hgt = 0.5f * CLAMPV((float)(la - lb) / (float)(lt - lb), 0.0f, 1.0f);
    return up ? hgt : -hgt;
}

// ---- the scan along an edge line (both kernels) ---------------------------------------
// Flags of this pass along the edge lines: FHF(line, x) this pass's edge between lines
// `line` and `line + 1` at x, FVF(r, c) the crossing edge between c and c + 1 on line r
// (0 outside the image).
#define FHF(ln, x) ((((ln) >= 0) & ((ln) < nl) & ((x) >= 0) & ((x) < n)) ? ((fl[(x) * along + (ln) * across] & prim) != 0u) : 0)
#define FVF(r, c) ((((r) >= 0) & ((r) < nl) & ((c) >= 0) & ((c) < n - 1)) ? ((fl[(c) * along + (r) * across] & cross) != 0u) : 0)
// an X junction at c | c + 1: both rows of the edge line cross there (a run splits in mode "fit")
#define SPLIT(line, c) (FVF(line, c) & FVF((line) + 1, c))
// the same where 0 <= c < n - 1 and line + 1 < nl are known: no bounds to test
#define SPLIT_IN(line, c) ((fl[(c) * along + (line) * across] & fl[(c) * along + ((line) + 1) * across] & cross) != 0u)
// A checker cell (mode "fit"): a run of one pixel crossed on both rows at both ends (noise,
// dither, checkerboards): no silhouette can be read from it, so it stays as it is.
#define CHECKER(line, x) (SPLIT(line, (x) - 1) & SPLIT(line, x))

// The scan between lines dominates (the article): the next position from p that starts a
// run, i.e. holds this pass's edge (n when none). With `fit` (mode "fit") it passes over
// checker cells and over isolated one-pixel runs with no crossing edge at either end
// (straight, so the weights pass would leave them as they are). p follows a run's end or
// a skipped cell, so any such position starts a run. On rows as stored eight positions
// are tested at once from aligned words of the row's flags (and the next row's, in mode
// "fit"): the word holding p with the positions before p masked off, then word by word,
// so dense short runs (grain) or checker cells (noise) cost a branch per word instead of
// several per position. Words are read aligned (vload8 is a call on PoCL, see
// docs/pocl.md#word-scan); the second row is aligned when rows are a multiple of 8.
// The word the scan read last: its position q and its live bytes. A run found in a word
// mostly ends in it, so the next scan goes on from the same word.
typedef struct {
    int q;
    ulong live;
    int cq;              // the position whose flags hp, vp, sp hold (q + 7 of the last full word)
    ulong hp, vp, sp;    // there: this pass's edge, a crossing edge on either row, on both
} ScanWord;

#define SCAN_START {-16, 0ul, -16, 0ul, 0ul, 0ul}
// the first live byte: the byte flags below its lowest set bit, counted by a multiply
// (clz is a library call on PoCL)
#define FIRST_BYTE(m) ((int)(((((m) & (~(m) + 1ul)) - 1ul) & 0x0101010101010101ul) * 0x0101010101010101ul >> 56))

// One weights pass (a direction over the image): which lines, their strides in the flag
// and luma planes and in the weights plane, which flag bits step and cross, and the search
// settings. The host fills it field by field (gpgpu_fx/effects/mlaa.py, PASS_FIELDS).
typedef struct {
    int n, nl;                     // pixels per edge line, edge lines
    int along, across;             // flag-plane strides along and across a line
    int lalong, lacross;           // luma-plane strides
    int oalong, oacross;           // weights-plane strides
    int ostride, onext, oprev;     // weights bytes: per pixel, from the next / previous side
    uint prim, cross;              // the flag bit of this pass's edges, of the crossing ones
    int maxs, refine, thr;         // search length, luma refinement, X-junction luma threshold
} MlaaPass;
#define MLAA_PASS_FIELDS(P) \
    const int n = P.n, nl = P.nl, along = P.along, across = P.across, lalong = P.lalong, \
              lacross = P.lacross, oalong = P.oalong, oacross = P.oacross, ostride = P.ostride, \
              onext = P.onext, oprev = P.oprev, maxs = P.maxs, refine = P.refine, thr = P.thr; \
    const uint prim = P.prim, cross = P.cross

GFX_INLINE int scan_next(__global const uchar* restrict fl, int n, int nl, int along, int across,
                         uint prim, uint cross, int line, int p, int fit, ScanWord* w) {
    if (along == 1) {
        int base = line * across, nb = base + across;
        uint ps = prim >> 1, cs = cross >> 1;
        const ulong ones = 0x0101010101010101ul;
        int al = (across & 7) == 0;
        int q;
        ulong keep = ~0ul, inside = ~0ul;
        if (p >= w->q && p < w->q + 8) {
            ulong live = w->live & (~0ul << (8 * (p - w->q)));
            if (live) return w->q + FIRST_BYTE(live);
            q = w->q + 8;
        } else {
            // the word holding p, positions before p masked off (and bytes before the row's start)
            q = p - ((base + p) & 7);
            keep = ~0ul << (8 * (p - q));
            inside = q < 0 ? ~0ul << (8 * -q) : ~0ul;
        }
        while (q + 8 < n) {  // (the crossing edges at q + 7 need q + 8 < n)
            ulong t = *(__global const ulong*)(fl + base + q);
            ulong live = (t >> ps) & ones & inside;
            if (fit && live) {
                // checker cells and lone one-pixel runs from both rows' crossing edges;
                // position q - 1 from the last word (or read as bytes), q + 8 as a byte
                ulong b = al ? *(__global const ulong*)(fl + nb + q) : as_ulong(vload8(0, fl + nb + q));
                ulong vt = (t >> cs) & ones & inside, vb = (b >> cs) & ones & inside;
                if (w->cq != q - 1) {
                    uint ft = q > 0 ? fl[base + q - 1] : 0u, fb = q > 0 ? fl[nb + q - 1] : 0u;
                    w->hp = (ft & prim) != 0u;
                    w->vp = ((ft | fb) & cross) != 0u;
                    w->sp = (ft & fb & cross) != 0u;
                }
                ulong s = vt & vb, v = vt | vb;
                ulong hn = (live >> 8) | ((ulong)((fl[base + q + 8] & prim) != 0u) << 56);
                ulong checker = s & ((s << 8) | w->sp);
                ulong lone = ~((live << 8) | w->hp) & ~hn & ~(v | (v << 8) | w->vp);
                w->cq = q + 7;
                w->hp = live >> 56;
                w->vp = v >> 56;
                w->sp = s >> 56;
                live &= ~(checker | lone);
            }
            w->q = q;
            w->live = live;
            live &= keep;
            if (live) return q + FIRST_BYTE(live);
            keep = inside = ~0ul;
            q += 8;
        }
        p = MAXV(p, q);
    }
    for (; p < n; p++)
        if (FHF(line, p) && !(fit && CHECKER(line, p))) return p;
    return n;
}
// The horizontal pass. Work-item `line` handles the edge between lines `line` and
// `line + 1` of an image of `nl` lines of `n` pixels. Input element (pos, line) is at
// pos * along + line * across of `fl` (along = 1, across = n: the image's rows as stored,
// or the transposed image's rows for the vertical pass; along = w, across = 1 walks the
// columns in place, which the tests use to check the transposed route bit for bit).
// The luma plane `lu` is read at pos * lalong + line * lacross: never transposed, since
// the refinement reads it only at run ends (a few scattered bytes).
// Output element (pos, line) is byte `pos * oalong + line * oacross` times `ostride`
// plus `onext` (share from the next line) or `oprev` (share from the previous line) of
// `wts`: the horizontal pass writes bytes 0/1 of the packed plane, the vertical pass on
// the transposed flags writes bytes 2/3 at the transposed-back position, so the transpose
// back costs only the (few) written bytes. `prim` is the flag bit of this pass's edges,
// `cross` the bit of the crossing ones. `maxs`: a pixel sees crossing edges at most maxs
// pixels away; a longer run looks straight to it (the maximum search length).
__kernel void mlaa_weights(__global const uchar* restrict fl, __global const uchar* restrict lu,
                           __global uchar* restrict wts, MlaaPass P) {
    MLAA_PASS_FIELDS(P);
    int line = get_global_id(0);
    GFX_GUARD(line, nl - 1);
    int base = line * across, nbase = base + across;
    int p = 0;
    ScanWord sw = SCAN_START;
    while ((p = scan_next(fl, n, nl, along, across, prim, cross, line, p, 0, &sw)) < n) {
        int x0 = p;
        while (p < n && (fl[base + p * along] & prim)) p++;
        int x1 = p - 1;
        // crossing edges at the left end sit on the pixel before x0, at the right end on x1
        float hl = 0.0f, hr = 0.0f;
        for (int side = 0; side < 2; side++) {
            int inside = side ? x1 : x0, beyond = side ? x1 + 1 : x0 - 1;
            if (beyond < 0 || beyond >= n) continue;
            int e = base + MINV(inside, beyond) * along;
            uint up = fl[e] & cross, dn = fl[e + across] & cross;
            int la = 0, lb = 0, lt = 0;
            if (refine && (up != dn)) {
                int lbase = line * lacross;
                int r = up ? lbase : lbase + lacross;  // the stepping line
                int o = up ? lbase + lacross : lbase;
                la = lu[r + inside * lalong];
                lb = lu[o + inside * lalong];
                lt = lu[r + ((x0 + x1) >> 1) * lalong];
            }
            float eh = end_height(up, dn, refine, la, lb, lt);
            if (side) hr = eh; else hl = eh;
        }
        if (hl == 0.0f && hr == 0.0f) continue;  // a straight edge stays as it is
        int len = x1 - x0 + 1;
        for (int x = x0; x <= x1; x++) {
            float a0 = (float)x0, a1 = (float)x1, el = hl, er = hr;
            if (len > maxs) {
                if (x - x0 >= maxs) { a0 = (float)(x - maxs); el = 0.0f; }
                if (x1 - x >= maxs) { a1 = (float)(x + maxs); er = 0.0f; }
            }
            float2 ar = shape_area((float)x, a0, a1, el, er);
            int o = x * oalong;
            wts[(o + line * oacross) * ostride + onext] = q255(ar.x);
            wts[(o + (line + 1) * oacross) * ostride + oprev] = q255(ar.y);
        }
    }
}

// ---- mode "fit" (the default): X junctions, corners, fitted staircases ---------------
// The same walk over edge lines as mlaa_weights, with three changes the numpy reference
// (fit_heights in gpgpu_fx/reference/mlaa.py) spells out: runs split at X junctions (both
// rows cross), whose thin diagonal is followed as a line; a step whose crossing edge goes
// on past it is a corner and stays sharp (Jimenez et al. 2012 detect corners the same
// way); checker cells stay as they are; Z shapes take the least-squares line through up to four step midpoints (their
// own two and the neighbouring stairs' far ones), L and U shapes the slope of the stair
// beyond each step.
#define FARGS __global const uchar* restrict fl, __global const uchar* restrict lu, int n, int nl, \
              int along, int across, int lalong, int lacross, uint prim, uint cross, int thr
#define FPASS fl, lu, n, nl, along, across, lalong, lacross, prim, cross, thr
#define FLU(r, x) ((int)lu[(x) * lalong + (r) * lacross])
// BUMP_LENGTH (a float literal) comes from the host: gpgpu_fx._shared.MLAA_BUMP_LENGTH

// An X junction at c (both rows cross) between xi (in the run) and xb: the side its thin
// diagonal steps to (+-1), 0 for a T or an unresolved X. Pixels A B / C D (columns c,
// c + 1): the diagonal of one colour that is one pixel thick (differs from the pixel above
// A or below D) is a thin line going through; its edges pair up around the other diagonal.
GFX_INLINE int fit_xsign(FARGS, int line, int xi, int xb, int c) {
    if (!FHF(line, xb)) return 0;
    int dm = FLU(line, c) - FLU(line + 1, c + 1), da = FLU(line, c + 1) - FLU(line + 1, c);
    int mn = ((dm < thr) & (dm > -thr)) & (FHF(line - 1, c) | FHF(line + 1, c + 1));
    int an = ((da < thr) & (da > -thr)) & (FHF(line - 1, c + 1) | FHF(line + 1, c));
    if (mn == an) return 0;
    int left = xb < xi;
    return (mn == left) ? 1 : -1;
}

// Kind of a run end between xi (in the run) and xb (beyond): +-1 a step toward line -+ 1
// with a stair beyond it, +-2 a bump (nothing beyond), 0 none (corner, T, unresolved X,
// border). See _Lines.end in the reference.
GFX_INLINE int fit_end(FARGS, int line, int xi, int xb) {
    if (xb < 0 || xb >= n) return 0;
    int c = MINV(xi, xb);  // 0 <= c < n - 1, and rows line and line + 1 exist: no bounds to test
    int e = c * along + line * across;
    int u = (fl[e] & cross) != 0u, d = (fl[e + across] & cross) != 0u;
    if (!(u | d)) return 0;
    int sg = u - d;
    if (u & d) {
        sg = fit_xsign(FPASS, line, xi, xb, c);
        if (sg == 0) return 0;
    }
    int r = line - sg;  // the line the stair beyond lies on (line + 1 always exists)
    if (r < 0 || !(fl[xb * along + r * across] & prim)) {
        // no stair beyond the step: a corner where the crossing edge goes on past it
        // (Jimenez et al. 2012 detect corners by the same continuation), unless it stops
        // one pixel further with a stair going on beyond it there (a staircase with
        // two-pixel risers: near 45 degrees, on curves), else a bump
        int r1 = sg > 0 ? line - 1 : line + 2, r2 = sg > 0 ? line - 2 : line + 3;
        return (FVF(r1, c) & (FVF(r2, c) | !FHF(line - 2 * sg, xb))) ? 0 : 2 * sg;
    }
    return sg;
}

// x of the far step of the stair beyond a step end, -1 when that stair does not go on
// the same way
GFX_INLINE int fit_far(FARGS, int line, int xi, int xb, int sg, int maxs) {
    int ln = line - sg;
    int step = xb < xi ? -1 : 1;
    int x = xb, k = 0;
    while (k < maxs) {
        int nx = x + step;
        if (nx < 0 || nx >= n || !FHF(ln, nx) || SPLIT(ln, MINV(x, nx))) break;
        x = nx;
        k++;
    }
    if (k >= maxs || fit_end(FPASS, ln, x, x + step) != sg) return -1;
    return step < 0 ? x : x + 1;
}

GFX_INLINE float fit_refine(FARGS, int line, int sg, int inside, int mid) {
    int r = sg > 0 ? line : line + 1, o = sg > 0 ? line + 1 : line;
    int la = FLU(r, inside), lb = FLU(o, inside), lt = FLU(r, mid);
    return lt == lb ? 1.0f : CLAMPV((float)(la - lb) / (float)(lt - lb), 0.0f, 1.0f);
}

// (above, below) area of a linear height from ha to hb over half a pixel column
GFX_INLINE float2 half_areas(float ha, float hb) {
    if (ha >= 0.0f && hb >= 0.0f) return (float2)(0.25f * (ha + hb), 0.0f);
    if (ha <= 0.0f && hb <= 0.0f) return (float2)(0.0f, -0.25f * (ha + hb));
    float t = ha / (ha - hb);
    if (ha > 0.0f) return (float2)(0.25f * ha * t, -0.25f * hb * (1.0f - t));
    return (float2)(0.25f * hb * (1.0f - t), -0.25f * ha * t);
}

// The run's height model (see fit_heights in the reference), with the slopes as factors
// so that evaluating it costs no division. Z: one line h = hm + (X - xm) k, clamped to
// [-1, 1] (the fit takes the phase: no refinement).
GFX_INLINE float fit_zh(float hm, float xm, float k, float X) { return CLAMPV(hm + (X - xm) * k, -1.0f, 1.0f); }

// L and U: |h| from each stepping end down to the edge line, gl / gr the end heights
// (0.5 x refinement, 0 without a step) over lengths 1 / il and 1 / ir; for a U (`both`)
// each L reaches the middle m only. The height keeps the sign of the steps throughout.
GFX_INLINE float fit_lh(float gl, float gr, float al, float ar, float il, float ir, int both, float m, float X) {
    float wl = (!both || X <= m) ? gl : 0.0f, wr = (!both || X >= m) ? gr : 0.0f;
    float h = wl * CLAMPV(1.0f - (X - al) * il, 0.0f, 1.0f) + wr * CLAMPV(1.0f - (ar - X) * ir, 0.0f, 1.0f);
    return MINV(h, 1.0f);
}

__kernel void mlaa_weights_fit(__global const uchar* restrict fl, __global const uchar* restrict lu,
                               __global uchar* restrict wts, MlaaPass P) {
    MLAA_PASS_FIELDS(P);
    int line = get_global_id(0);
    GFX_GUARD(line, nl - 1);
    int base = line * across;
    int p = 0;
    ScanWord sw = SCAN_START;
    while ((p = scan_next(fl, n, nl, along, across, prim, cross, line, p, 1, &sw)) < n) {
        int x0 = p;
        while (p + 1 < n && (fl[base + (p + 1) * along] & prim) && !SPLIT_IN(line, p)) p++;
        int x1 = p;
        p++;
        int el = fit_end(FPASS, line, x0, x0 - 1), er = fit_end(FPASS, line, x1, x1 + 1);
        if (el == 0 && er == 0) continue;
        int on = line * oacross, op = (line + 1) * oacross;
        if (x0 == x1 && el != 1 && el != -1 && er != 1 && er != -1) {
            // one pixel, no stair beyond either end (bumps: grain, dots, dash ends), in
            // closed form: each stepping end's height 0.5 r falls to 0 at the middle, a
            // quarter pixel of area each side of it, r the refinement; a Z (opposite
            // bumps) crosses the line there, 1/8 on each side
            int o = x0 * oalong;
            if (el && er && (el > 0) != (er > 0)) {
                wts[(o + on) * ostride + onext] = q255(0.125f);
                wts[(o + op) * ostride + oprev] = q255(0.125f);
            } else {
                float rl = (refine && el) ? fit_refine(FPASS, line, el > 0 ? 1 : -1, x0, x0) : 1.0f;
                float rr = (refine && er) ? fit_refine(FPASS, line, er > 0 ? 1 : -1, x0, x0) : 1.0f;
                uchar w = q255(0.125f * ((el ? rl : 0.0f) + (er ? rr : 0.0f)));
                int up = (el ? el : er) > 0;
                wts[(o + on) * ostride + onext] = up ? w : (uchar)0;
                wts[(o + op) * ostride + oprev] = up ? (uchar)0 : w;
            }
            continue;
        }
        float a = (float)x0, b = (float)(x1 + 1), m = 0.5f * (a + b);
        int mid = (x0 + x1) >> 1;
        int sl = el > 0 ? 1 : (el < 0 ? -1 : 0), sr = er > 0 ? 1 : (er < 0 ? -1 : 0);
        int fl_ = (el == 1 || el == -1) ? fit_far(FPASS, line, x0, x0 - 1, sl, maxs) : -1;
        int fr_ = (er == 1 || er == -1) ? fit_far(FPASS, line, x1, x1 + 1, sr, maxs) : -1;
        int both = (sl != 0) & (sr != 0);
        if (both & (sl != sr)) {
            // Z: least squares x = p + q h over the step midpoints; k = 1 / q
            float sh = 0.5f * (float)(sl + sr), sx = a + b, cnt = 2.0f;
            if (fl_ >= 0) { sh += 1.5f * (float)sl; sx += (float)fl_; cnt += 1.0f; }
            if (fr_ >= 0) { sh += 1.5f * (float)sr; sx += (float)fr_; cnt += 1.0f; }
            float hm = sh / cnt, xm = sx / cnt;
            float shh = 0.0f, shx = 0.0f, dh;
            dh = 0.5f * (float)sl - hm; shh += dh * dh; shx += dh * (a - xm);
            dh = 0.5f * (float)sr - hm; shh += dh * dh; shx += dh * (b - xm);
            if (fl_ >= 0) { dh = 1.5f * (float)sl - hm; shh += dh * dh; shx += dh * ((float)fl_ - xm); }
            if (fr_ >= 0) { dh = 1.5f * (float)sr - hm; shh += dh * dh; shx += dh * ((float)fr_ - xm); }
            float k = shh / shx;
            float h0 = fit_zh(hm, xm, k, a);
            for (int x = x0; x <= x1; x++) {
                float X = (float)x;
                float h1 = fit_zh(hm, xm, k, X + 0.5f), h2 = fit_zh(hm, xm, k, X + 1.0f);
                float2 a1 = half_areas(h0, h1), a2 = half_areas(h1, h2);
                h0 = h2;
                int o = x * oalong;
                wts[(o + on) * ostride + onext] = q255(a1.x + a2.x);
                wts[(o + op) * ostride + oprev] = q255(a1.y + a2.y);
            }
        } else {
            // L and U: from each step over the stair beyond it, else half the run, a bump
            // over at most BUMP_LENGTH
            float rl = (refine && sl) ? fit_refine(FPASS, line, sl, x0, mid) : 1.0f;
            float rr = (refine && sr) ? fit_refine(FPASS, line, sr, x1, mid) : 1.0f;
            float hlen = 0.5f * (b - a), fm = (float)maxs;
            float ll = hlen, lr = hlen;
            if (el == 2 || el == -2) ll = MINV(ll, BUMP_LENGTH);
            if (er == 2 || er == -2) lr = MINV(lr, BUMP_LENGTH);
            if (fl_ >= 0) ll = both ? MINV(a - (float)fl_, ll) : a - (float)fl_;
            if (fr_ >= 0) lr = both ? MINV((float)fr_ - b, lr) : (float)fr_ - b;
            float gl = sl ? 0.5f * rl : 0.0f, gr = sr ? 0.5f * rr : 0.0f;
            float il = 1.0f / MINV(ll, fm), ir = 1.0f / MINV(lr, fm);
            // the area lies on the steps' side of the edge line: above it (the first line's
            // pixel, share from the second) for steps toward the first line
            int up = (sl ? sl : sr) > 0;
            float h0 = fit_lh(gl, gr, a, b, il, ir, both, m, a);
            for (int x = x0; x <= x1; x++) {
                float X = (float)x;
                float h1 = fit_lh(gl, gr, a, b, il, ir, both, m, X + 0.5f);
                float h2 = fit_lh(gl, gr, a, b, il, ir, both, m, X + 1.0f);
                uchar w = q255(0.25f * (h0 + h1) + 0.25f * (h1 + h2));
                h0 = h2;
                int o = x * oalong;
                wts[(o + on) * ostride + onext] = up ? w : (uchar)0;
                wts[(o + op) * ostride + oprev] = up ? (uchar)0 : w;
            }
        }
    }
}

// Transpose of the flag plane (h x w -> w x h) with the H and V bits exchanged: the flag
// plane of the transposed image. One band of 16 rows per work-item, in 16 x 16 blocks
// held in registers: 16 vector loads, 16 vector stores (static swizzles, portable
// OpenCL C), faster than a per-byte loop over 64-row bands; the remainder columns and
// rows go byte by byte.
#define TBAND 16
GFX_INLINE uchar swap_bits(uchar v) { return (uchar)(((v & FLAG_H) << 1) | ((v & FLAG_V) >> 1)); }
#define TCOL(J) (uchar16)(r[0].s##J, r[1].s##J, r[2].s##J, r[3].s##J, r[4].s##J, r[5].s##J, r[6].s##J, \
                          r[7].s##J, r[8].s##J, r[9].s##J, r[10].s##J, r[11].s##J, r[12].s##J, r[13].s##J, \
                          r[14].s##J, r[15].s##J)
#define TSWAP(c) ((((c) & (uchar16)FLAG_H) << (uchar16)1) | (((c) & (uchar16)FLAG_V) >> (uchar16)1))
#define TPUT(J, K) vstore16(TSWAP(TCOL(J)), 0, at + (x + K) * h + y0)

__kernel void mlaa_transpose(__global const uchar* restrict a, __global uchar* restrict at, int w, int h) {
    int y0 = get_global_id(0) * TBAND;
    if (y0 >= h) return;
    int nb = min(TBAND, h - y0);
    int x = 0;
    if (nb == TBAND) {
        for (; x + 16 <= w; x += 16) {
            uchar16 r[16];
            for (int i = 0; i < 16; i++) r[i] = vload16(0, a + (y0 + i) * w + x);
            TPUT(0, 0); TPUT(1, 1); TPUT(2, 2); TPUT(3, 3); TPUT(4, 4); TPUT(5, 5); TPUT(6, 6); TPUT(7, 7);
            TPUT(8, 8); TPUT(9, 9); TPUT(a, 10); TPUT(b, 11); TPUT(c, 12); TPUT(d, 13); TPUT(e, 14); TPUT(f, 15);
        }
    }
    for (; x < w; x++)
        for (int y = y0; y < y0 + nb; y++) at[x * h + y] = swap_bits(a[y * w + x]);
}

// The explicit transpose back (the tests' route): bytes 2/3 of the packed plane from a
// transposed w x h plane of byte pairs (share from the next / previous column).
__kernel void mlaa_untranspose(__global const uchar2* restrict t, __global uchar* restrict wts,
                               int w, int h) {
    int y = get_global_id(0);
    GFX_GUARD(y, h);
    for (int x = 0; x < w; x++) {
        uchar2 v = t[x * h + y];
        wts[(y * w + x) * 4 + 2] = v.x;
        wts[(y * w + x) * 4 + 3] = v.y;
    }
}

// ---- blending ------------------------------------------------------------------------
// out = c + sum_k w_k (n_k - c) over the four neighbours, weights in 1/255. A pixel can
// take at most 0.5 from each side; where the four sum past 1 they are scaled to sum 1.
GFX_INLINE void norm_weights(int* wu, int* wd, int* wl, int* wr) {
    int tot = *wu + *wd + *wl + *wr;
    if (tot > 255) {
        *wu = *wu * 255 / tot; *wd = *wd * 255 / tot;
        *wl = *wl * 255 / tot; *wr = *wr * 255 / tot;
    }
}

#ifndef MODE
#define MODE 0
#endif
// mode "fit": one direction per pixel, the one with the larger weight (a tie half of each);
// a pixel between two edges of it takes w^2 / (w1 + w2) from each (select_weights in the
// reference)
GFX_INLINE void select_weights(int* wu, int* wd, int* wl, int* wr) {
    int hv = MAXV(*wu, *wd), vv = MAXV(*wl, *wr);
    if (hv > vv) { *wl = 0; *wr = 0; }
    else if (vv > hv) { *wu = 0; *wd = 0; }
    else { *wu >>= 1; *wd >>= 1; *wl >>= 1; *wr >>= 1; }
    // (with one side zero the other keeps its weight: w^2 / w, no division needed)
    int t = *wu + *wd;
    if (*wu && *wd) { *wu = *wu * *wu / t; *wd = *wd * *wd / t; }
    t = *wl + *wr;
    if (*wl && *wr) { *wl = *wl * *wl / t; *wr = *wr * *wr / t; }
}

#if PIX == 0
GFX_INLINE uint blend_px(uint c, uint u, uint d, uint l, uint r, int wu, int wd, int wl, int wr) {
    int wc = 255 - (wu + wd + wl + wr);
    uint o = 0u;
    for (int s = 0; s < 32; s += 8) {
        int v = wc * (int)((c >> s) & 255u) + ((wu * (int)((u >> s) & 255u) + wd * (int)((d >> s) & 255u))
                + (wl * (int)((l >> s) & 255u) + wr * (int)((r >> s) & 255u)));
        o |= (uint)((v + 127) / 255) << s;
    }
    return o;
}
#endif

// One work-item per row. Packed weights per pixel: byte 0 the share from the pixel below,
// 1 from above (horizontal pass), 2 from the right, 3 from the left (vertical pass).
// Pixels without weights (almost all) are copied sixteen at a time.
__kernel void mlaa_blend(__global const SRC_T* restrict src, __global SRC_T* restrict dst,
                         __global const uint* restrict wts, int w, int h) {
    int y = get_global_id(0);
    GFX_GUARD(y, h);
    int row = y * w;
    int x = 0;
    while (x < w) {
        int i = row + x;
        if (x + 16 <= w) {
            uint16 q = vload16(0, wts + i);
            uint8 q8 = q.lo | q.hi;
            uint4 q4 = q8.lo | q8.hi;
            if ((q4.x | q4.y | q4.z | q4.w) == 0u) {
#if PIX == 0
                vstore16(vload16(0, src + i), 0, dst + i);
#else
                for (int k = 0; k < 16 * CH; k++) ST(dst, i * CH + k, LD(src, i * CH + k));
#endif
                x += 16;
                continue;
            }
        }
        uint wv = wts[i];
        int wd = (int)(wv & 255u), wu = (int)((wv >> 8) & 255u);
        int wr = (int)((wv >> 16) & 255u), wl = (int)(wv >> 24);
#if PIX == 0
        uint c = src[i];
        if (wv == 0u) { dst[i] = c; x++; continue; }
#if MODE == 1
        select_weights(&wu, &wd, &wl, &wr);
#endif
        norm_weights(&wu, &wd, &wl, &wr);
        // a zero weight never reads its neighbour, so out-of-image ones are never used
        uint u = wu ? src[i - w] : 0u, d = wd ? src[i + w] : 0u;
        uint l = wl ? src[i - 1] : 0u, r = wr ? src[i + 1] : 0u;
        dst[i] = blend_px(c, u, d, l, r, wu, wd, wl, wr);
#else
        int o = i * CH;
        if (wv == 0u) {
            for (int k = 0; k < CH; k++) ST(dst, o + k, LD(src, o + k));
            x++;
            continue;
        }
#if MODE == 1
        select_weights(&wu, &wd, &wl, &wr);
#endif
        norm_weights(&wu, &wd, &wl, &wr);
        for (int k = 0; k < CH; k++) {
            VAL_T c = LD(src, o + k);
            VAL_T u = wu ? LD(src, o - w * CH + k) : c, d = wd ? LD(src, o + w * CH + k) : c;
            VAL_T l = wl ? LD(src, o - CH + k) : c, r = wr ? LD(src, o + CH + k) : c;
#if PIX == 1
            int v = (255 - (wu + wd + wl + wr)) * (int)c + ((wu * (int)u + wd * (int)d) + (wl * (int)l + wr * (int)r));
            dst[o + k] = (uchar)((v + 127) / 255);
#else
            // float: mixes of the original values, never clipped
            float v = (float)(255 - (wu + wd + wl + wr)) * c
                      + (((float)wu * u + (float)wd * d) + ((float)wl * l + (float)wr * r));
            ST(dst, o + k, v * (1.0f / 255.0f));
#endif
        }
#endif
        x++;
    }
}

// The article's debug view: green where a horizontal discontinuity was found (H), blue
// for vertical (V), red for both, the pixel unchanged elsewhere (alpha always kept).
__kernel void mlaa_show(__global const SRC_T* restrict src, __global SRC_T* restrict dst,
                        __global const uchar* restrict fl, int w, int h) {
    int y = get_global_id(0);
    GFX_GUARD(y, h);
    for (int x = 0; x < w; x++) {
        int i = y * w + x;
        uint f = fl[i] & (FLAG_H | FLAG_V);
#if PIX == 0
        uint c = src[i];
        uint a = c & 0xff000000u;
        dst[i] = f == 0u ? c : (f == FLAG_H ? (a | 0x0000ff00u) : (f == FLAG_V ? (a | 0x00ff0000u) : (a | 0x000000ffu)));
#else
#if PIX == 1
        const VAL_T one = (VAL_T)255;
#else
        const VAL_T one = (VAL_T)1.0f;
#endif
        int o = i * CH;
        for (int k = 0; k < CH; k++) ST(dst, o + k, LD(src, o + k));
#if CH >= 3  /* the host widens 1-2 channel images to RGB(A) first */
        if (f != 0u) {
            ST(dst, o, f == (FLAG_H | FLAG_V) ? one : (VAL_T)0);
            ST(dst, o + 1, f == FLAG_H ? one : (VAL_T)0);
            ST(dst, o + 2, f == FLAG_V ? one : (VAL_T)0);
        }
#endif
#endif
    }
}
