"""numpy reference for :mod:`gpgpu_fx.effects.procedural`: lattice noises, fractals and
domain warp in 2D and 3D, in float64, written for clarity.

* value noise: hashed values in [-1, 1) at the integer lattice, blended with the cubic
  Hermite step 3t^2 - 2t^3 per axis;
* cubic value noise: the 4 x 4 (x 4) nearest values through the cubic
  ``t^3 p + t^2 ((a - b) - p) + t (c - a) + b``, ``p = (d - c) - (a - b)`` per axis, divided
  by (3/2)^dims;
* gradient ("perlin") noise: unit gradients at the lattice, quintic fade
  6t^5 - 15t^4 + 10t^3 (Perlin 2002);
* OpenSimplex2 / OpenSimplex2S (K.jpg), each vertex contributing (r^2 - |d|^2)^4 (g . d).
  2D: the triangular lattice reached by the skew F2 = (sqrt 3 - 1)/2, r^2 = 1/2 or 2/3;
  this reference sums every vertex of the 4 x 4 neighbourhood, the kernel only the 3 or 4
  that can reach the point. 3D: the body-centred cubic lattice (integer points and cell
  centres, the latter hashed with seed mix ^ BCC_FLIP) in the frame rotated by
  p -> (2/3)(x + y + z)(1, 1, 1) - p, r^2 = 1/2 or 3/4; this reference sums all 16 corners
  of the point's cell on both grids (a grid point outside the cell is more than 1 > r away
  on some axis), the kernel only the 4 or 10 that can reach the point.

Every type is divided by its bound (``gpgpu_fx._noise_tables.lattice_bounds``), so its
range is [-1, 1]. Fractals and warps follow FastNoise Lite's documented semantics:

* octave o samples at frequency * lacunarity**o with seed + o; weights start at the
  fractal bounding 1 / sum(gain**o) and shrink by gain per octave;
* fbm: sum += n amp; ridged: sum += (1 - 2|n|) amp; pingpong: sum += (2 pp(n) - 1) amp
  with pp = triangle wave of (n + 1) * ping_pong_strength;
* weighted strength w: after each octave amp *= lerp(1, s, w) with s = min(n + 1, 2) / 2
  (fbm), 1 - |n| (ridged), pp (pingpong): loud octaves damp the next ones;
* domain warp: p += warp_amp * bounding * gain**k * (n_x(p_k), n_y(p_k)[, n_z(p_k)]) per
  warp octave k, at frequency warp_frequency * lacunarity**k with seed + k; ``progressive``
  samples each octave at the point warped so far, ``independent`` always at the original
  point, ``single`` is one octave at full amplitude.
"""

from __future__ import annotations

import numpy as np

from .._noise_tables import (BCC_FLIP, BCC_ROT, LATTICE_TYPES, OS2_R2, OS2_R2_3D, OS2S_R2,
                             OS2S_R2_3D, SKEW_F2, SKEW_G2, WARP_MIX_X, WARP_MIX_Y, WARP_MIX_Z,
                             fractal_bounding, gradients2, gradients3,
                             lattice_bounds, lattice_hash, lattice_hash3, lattice_plan,
                             seed_mix)


def _wrap(a, period: int):
    return np.mod(a, period) if period else a


def _value(h):
    return h.astype(np.uint32).view(np.int32).astype(np.float64) / 2.0**31


def _grad(h, *d):
    """g(h) . d for the 2D or 3D gradient table (by the number of offsets)."""
    if len(d) == 2:
        g = gradients2().astype(np.float64)
        k = (h >> np.uint32(26)).astype(np.int64)
    else:
        g = gradients3()
        k = (h >> np.uint32(28)).astype(np.int64)
    return sum(g[k, a] * d[a] for a in range(len(d)))


def _hermite(t):
    return t * t * (3 - 2 * t)


def _quintic(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


def _lerp(a, b, t):
    return a + t * (b - a)


def _cubic(a, b, c, d, t):
    p = (d - c) - (a - b)
    return t * t * t * p + t * t * ((a - b) - p) + t * (c - a) + b


def _cell(p):
    """Integer cell corners and fractions of coordinate arrays."""
    base = [np.floor(c) for c in p]
    return [b.astype(np.int64) for b in base], [c - b for c, b in zip(p, base)]


def _bound(name: str, dims: int) -> float:
    return lattice_bounds(dims)[name]


def _hash(sm, *idx):
    """The 2D or 3D lattice hash (by the number of indices)."""
    return lattice_hash(sm, *idx) if len(idx) == 2 else lattice_hash3(sm, *idx)


def _blend(sm, p, period, fade, corner):
    """sum over the corners c of p's lattice cell of prod_axes(fade weight) * corner(hash of
    c, offsets p - c): value and gradient noise alike."""
    period = period or (0,) * len(p)
    base, frac = _cell(p)
    t = [fade(f) for f in frac]
    tot = 0.0
    for c in np.ndindex(*([2] * len(p))):
        w = np.prod([ti if ci else 1 - ti for ti, ci in zip(t, c)], axis=0)
        idx = [_wrap(b + ci, per) for b, ci, per in zip(base, c, period)]
        tot = tot + w * corner(_hash(sm, *idx), [f - ci for f, ci in zip(frac, c)])
    return tot


def value(sm, *p, period=None):
    """Value noise at coordinates ``p`` (2 or 3 arrays), lattice periods ``period``."""
    return _blend(sm, p, period, _hermite, lambda h, d: _value(h))


def value_cubic(sm, *p, period=None):
    period = period or (0,) * len(p)
    base, frac = _cell(p)

    def rec(axes_left, fixed):  # the cubic along axis axes_left - 1, inner axes first
        vals = []
        for o in (-1, 0, 1, 2):
            idx = (o,) + fixed
            if axes_left == 1:
                ix = [_wrap(b + i, per) for b, i, per in zip(base, idx, period)]
                vals.append(_value(_hash(sm, *ix)))
            else:
                vals.append(rec(axes_left - 1, idx))
        return _cubic(*vals, frac[axes_left - 1])

    return rec(len(p), ()) / _bound("value_cubic", len(p))


def perlin(sm, *p, period=None):
    return _blend(sm, p, period, _quintic, lambda h, d: _grad(h, *d)) / _bound("perlin", len(p))


def _simplex2(sm, x, y, r2: float, bound: float):
    s = (x + y) * SKEW_F2
    xs, ys = x + s, y + s
    I, J = np.floor(xs), np.floor(ys)
    xi, yi = xs - I, ys - J
    t = (xi + yi) * SKEW_G2
    x0, y0 = xi - t, yi - t  # offset from vertex (I, J), unskewed
    I, J = I.astype(np.int64), J.astype(np.int64)
    tot = np.zeros_like(x0)
    for i in (-1, 0, 1, 2):
        for j in (-1, 0, 1, 2):
            dx = x0 - (i - (i + j) * SKEW_G2)
            dy = y0 - (j - (i + j) * SKEW_G2)
            a = np.maximum(r2 - dx * dx - dy * dy, 0.0)
            tot = tot + a ** 4 * _grad(lattice_hash(sm, I + i, J + j), dx, dy)
    return tot / bound


def bcc_rotate(x, y, z):
    """The 3D simplex types' frame: p -> (2/3)(x + y + z)(1, 1, 1) - p (its own inverse)."""
    r = (x + y + z) * BCC_ROT
    return r - x, r - y, r - z


def _simplex3(sm, x, y, z, r2: float, bound: float):
    p = bcc_rotate(x, y, z)
    tot = 0.0
    # grid A: integer points; grid B: cell centres, index i at i + 1/2
    for shift, mix in ((0.0, np.uint32(sm)), (0.5, np.uint32(sm) ^ np.uint32(BCC_FLIP))):
        base, frac = _cell([c - shift for c in p])
        for c in np.ndindex(2, 2, 2):
            d = [f - ci for f, ci in zip(frac, c)]
            a = np.maximum(r2 - sum(di * di for di in d), 0.0)
            h = _hash(mix, *[b + ci for b, ci in zip(base, c)])
            tot = tot + a ** 4 * _grad(h, *d)
    return tot / bound


def opensimplex2(sm, *p, period=None):
    if len(p) == 2:
        return _simplex2(sm, *p, OS2_R2, _bound("opensimplex2", 2))
    return _simplex3(sm, *p, OS2_R2_3D, _bound("opensimplex2", 3))


def opensimplex2s(sm, *p, period=None):
    if len(p) == 2:
        return _simplex2(sm, *p, OS2S_R2, _bound("opensimplex2s", 2))
    return _simplex3(sm, *p, OS2S_R2_3D, _bound("opensimplex2s", 3))


NOISES = {"value": value, "value_cubic": value_cubic, "perlin": perlin,
          "opensimplex2": opensimplex2, "opensimplex2s": opensimplex2s}
assert tuple(NOISES) == LATTICE_TYPES


def ping_pong(t):
    """Triangle wave with period 2: t for t in [0, 1], 2 - t for t in [1, 2]."""
    t = t - np.trunc(t * 0.5) * 2
    return np.where(t < 1, t, 2 - t)


def fractal_combine(octave_noise, octaves: int, fractal: str, gain: float = 0.5,
                    weighted_strength: float = 0.0, ping_pong_strength: float = 2.0):
    """FastNoise Lite's fractal sum of ``octave_noise(o)`` (the raw noise of octave o, an
    array) over ``octaves`` (module notes)."""
    if fractal == "none":
        return octave_noise(0)
    amp = fractal_bounding(octaves, gain)
    total = 0.0
    for o in range(octaves):
        n = np.asarray(octave_noise(o), np.float64)
        if fractal == "fbm":
            total = total + n * amp
            s = np.minimum(n + 1, 2) * 0.5
        elif fractal == "ridged":
            n = np.abs(n)
            total = total + (n * -2 + 1) * amp
            s = 1 - n
        elif fractal == "pingpong":
            n = ping_pong((n + 1) * ping_pong_strength)
            total = total + (n - 0.5) * 2 * amp
            s = n
        else:
            raise ValueError(f"unknown fractal {fractal!r}")
        amp = amp * _lerp(1.0, s, weighted_strength) * gain
    return total


def _split(row):
    k = len(row) // 2
    return row[:k], row[k:]


def fractal_sum(noise: str, p, plan, seed: int, fractal: str = "none",
                gain: float = 0.5, weighted_strength: float = 0.0,
                ping_pong_strength: float = 2.0):
    """Fractal sum of ``noise`` at coordinates ``p`` ((x, y) or (x, y, z) arrays, coordinate
    units) over the octaves of ``plan`` (``lattice_plan`` rows)."""
    fn = NOISES[noise]
    p = [np.asarray(c, np.float64) for c in p]

    def octave(o):
        freq, per = _split(plan[o])
        return fn(seed_mix(seed + o), *[c * np.float32(f) for c, f in zip(p, freq)], period=per)

    return fractal_combine(octave, len(plan), fractal, gain, weighted_strength,
                           ping_pong_strength)


def warp_coords(mode: str, noise: str, p, plan, seed: int, amp: float, gain: float = 0.5):
    """Domain-warped coordinates (float64 arrays) of ``p`` ((x, y) or (x, y, z))."""
    fn = NOISES[noise]
    p0 = [np.asarray(c, np.float64) for c in p]
    w = [c.copy() for c in p0]
    a = amp * (1.0 if mode == "single" else fractal_bounding(len(plan), gain))
    mixes = (WARP_MIX_X, WARP_MIX_Y, WARP_MIX_Z)[:len(p0)]
    for k, row in enumerate(plan):
        freq, per = _split(row)
        src = w if mode == "progressive" else p0
        sm = int(seed_mix(seed + k))
        lat = [c * np.float32(f) for c, f in zip(src, freq)]
        disp = [fn(np.uint32(sm ^ m), *lat, period=per) for m in mixes]
        w = [c + a * d for c, d in zip(w, disp)]
        a *= gain
        if mode == "single":
            break
    return w


def sample_grid(shape, offset=None):
    """Coordinates of the sample centres of an ``(H, W)`` image or ``(D, H, W)`` volume
    (float32, as the kernel computes them): x of column i is i + 0.5 + offset_x; returns
    broadcastable (x, y[, z])."""
    dims = len(shape)
    offset = tuple(offset) if offset is not None else (0.0,) * dims
    sizes = tuple(shape)[::-1]
    axes = [np.arange(m, dtype=np.float32) + np.float32(0.5) + np.float32(o)
            for m, o in zip(sizes, offset)]
    out = []
    for a, ax in enumerate(axes):  # axis a of (x, y, z) is array axis dims - 1 - a
        sh = [1] * dims
        sh[dims - 1 - a] = -1
        out.append(ax.reshape(sh))
    return np.broadcast_arrays(*out)


def image(shape, *, type: str = "opensimplex2", frequency: float = 0.01, seed: int = 0,
          fractal: str = "none", octaves: int = 3, lacunarity: float = 2.0, gain: float = 0.5,
          weighted_strength: float = 0.0, ping_pong_strength: float = 2.0,
          warp: str = "none", warp_type: str = "opensimplex2", warp_amp: float = 30.0,
          warp_frequency: float | None = None, warp_octaves: int = 3,
          tileable: bool = False, offset=None) -> np.ndarray:
    """The image (2D shape) or volume (3D shape) :func:`gpgpu_fx.noise` renders with the
    same settings, float64."""
    p = [c.astype(np.float64) for c in sample_grid(shape, offset)]
    n_oct = octaves if fractal != "none" else 1
    plan = lattice_plan(shape, frequency, n_oct, lacunarity, tileable)
    if warp != "none":
        wf = frequency if warp_frequency is None else warp_frequency
        w_oct = 1 if warp == "single" else warp_octaves
        wplan = lattice_plan(shape, wf, w_oct, lacunarity, tileable)
        p = warp_coords(warp, warp_type, p, wplan, seed, warp_amp, gain)
    return fractal_sum(type, p, plan, seed, fractal, gain, weighted_strength,
                       ping_pong_strength)
