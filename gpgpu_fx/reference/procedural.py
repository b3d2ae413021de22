"""numpy reference for :mod:`gpgpu_fx.effects.procedural`: lattice noises, fractals and
domain warp, in float64, written for clarity.

* value noise: hashed values in [-1, 1) at the integer lattice, blended with the cubic
  Hermite step 3t^2 - 2t^3;
* cubic value noise: the 4 x 4 nearest values through the cubic
  ``t^3 p + t^2 ((a - b) - p) + t (c - a) + b``, ``p = (d - c) - (a - b)`` per axis, / 9/4;
* gradient ("perlin") noise: unit gradients at the lattice, quintic fade
  6t^5 - 15t^4 + 10t^3 (Perlin 2002);
* OpenSimplex2 / OpenSimplex2S (K.jpg): the triangular lattice reached by the skew
  F2 = (sqrt 3 - 1)/2, each vertex contributing (r^2 - |d|^2)^4 (g . d), r^2 = 1/2 or 2/3.
  This reference sums every vertex of the 4 x 4 neighbourhood; the kernel evaluates only
  the 3 (OpenSimplex2) or 4 (OpenSimplex2S) that can reach the point.

Every type is divided by its bound (``gpgpu_fx._noise_tables.lattice_bounds``), so its
range is [-1, 1]. Fractals and warps follow FastNoise Lite's documented semantics:

* octave o samples at frequency * lacunarity**o with seed + o; weights start at the
  fractal bounding 1 / sum(gain**o) and shrink by gain per octave;
* fbm: sum += n amp; ridged: sum += (1 - 2|n|) amp; pingpong: sum += (2 pp(n) - 1) amp
  with pp = triangle wave of (n + 1) * ping_pong_strength;
* weighted strength w: after each octave amp *= lerp(1, s, w) with s = min(n + 1, 2) / 2
  (fbm), 1 - |n| (ridged), pp (pingpong): loud octaves damp the next ones;
* domain warp: p += warp_amp * bounding * gain**k * (n_x(p_k), n_y(p_k)) per warp octave k,
  at frequency warp_frequency * lacunarity**k with seed + k; ``progressive`` samples each
  octave at the point warped so far, ``independent`` always at the original point,
  ``single`` is one octave at full amplitude.
"""

from __future__ import annotations

import numpy as np

from .._noise_tables import (LATTICE_TYPES, OS2_R2, OS2S_R2, SKEW_F2, SKEW_G2, WARP_MIX_X,
                             WARP_MIX_Y, fractal_bounding, gradients2, lattice_bounds,
                             lattice_hash, lattice_plan, seed_mix)


def _wrap(a, period: int):
    return np.mod(a, period) if period else a


def _value(h):
    return h.astype(np.uint32).view(np.int32).astype(np.float64) / 2.0**31


def _grad(h, dx, dy):
    g = gradients2().astype(np.float64)
    k = (h >> np.uint32(26)).astype(np.int64)
    return g[k, 0] * dx + g[k, 1] * dy


def _hermite(t):
    return t * t * (3 - 2 * t)


def _quintic(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


def _lerp(a, b, t):
    return a + t * (b - a)


def _cubic(a, b, c, d, t):
    p = (d - c) - (a - b)
    return t * t * t * p + t * t * ((a - b) - p) + t * (c - a) + b


def value(sm, x, y, period=(0, 0)):
    X, Y = np.floor(x), np.floor(y)
    tx, ty = _hermite(x - X), _hermite(y - Y)
    X, Y = X.astype(np.int64), Y.astype(np.int64)

    def v(i, j):
        return _value(lattice_hash(sm, _wrap(X + i, period[0]), _wrap(Y + j, period[1])))

    return _lerp(_lerp(v(0, 0), v(1, 0), tx), _lerp(v(0, 1), v(1, 1), tx), ty)


def value_cubic(sm, x, y, period=(0, 0)):
    X, Y = np.floor(x), np.floor(y)
    tx, ty = x - X, y - Y
    X, Y = X.astype(np.int64), Y.astype(np.int64)
    rows = []
    for j in (-1, 0, 1, 2):
        vals = [_value(lattice_hash(sm, _wrap(X + i, period[0]), _wrap(Y + j, period[1])))
                for i in (-1, 0, 1, 2)]
        rows.append(_cubic(*vals, tx))
    return _cubic(*rows, ty) / lattice_bounds()["value_cubic"]


def perlin(sm, x, y, period=(0, 0)):
    X, Y = np.floor(x), np.floor(y)
    fx, fy = x - X, y - Y
    X, Y = X.astype(np.int64), Y.astype(np.int64)

    def c(i, j):
        h = lattice_hash(sm, _wrap(X + i, period[0]), _wrap(Y + j, period[1]))
        return _grad(h, fx - i, fy - j)

    u, v = _quintic(fx), _quintic(fy)
    n = _lerp(_lerp(c(0, 0), c(1, 0), u), _lerp(c(0, 1), c(1, 1), u), v)
    return n / lattice_bounds()["perlin"]


def _simplex(sm, x, y, r2: float, bound: float):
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


def opensimplex2(sm, x, y, period=(0, 0)):
    return _simplex(sm, x, y, OS2_R2, lattice_bounds()["opensimplex2"])


def opensimplex2s(sm, x, y, period=(0, 0)):
    return _simplex(sm, x, y, OS2S_R2, lattice_bounds()["opensimplex2s"])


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


def fractal_sum(noise: str, x, y, plan, seed: int, fractal: str = "none",
                gain: float = 0.5, weighted_strength: float = 0.0,
                ping_pong_strength: float = 2.0):
    """Fractal sum of ``noise`` at coordinates (x, y) (coordinate units) over the octaves of
    ``plan`` (``lattice_plan`` rows)."""
    fn = NOISES[noise]
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)

    def octave(o):
        fx, fy, px, py = plan[o]
        return fn(seed_mix(seed + o), x * np.float32(fx), y * np.float32(fy), (px, py))

    return fractal_combine(octave, len(plan), fractal, gain, weighted_strength,
                           ping_pong_strength)


def warp_coords(mode: str, noise: str, x, y, plan, seed: int, amp: float, gain: float = 0.5):
    """Domain-warped coordinates (float64) of (x, y) (module notes)."""
    fn = NOISES[noise]
    x0 = np.asarray(x, np.float64)
    y0 = np.asarray(y, np.float64)
    wx, wy = x0.copy(), y0.copy()
    a = amp * (1.0 if mode == "single" else fractal_bounding(len(plan), gain))
    for k, (fx, fy, px, py) in enumerate(plan):
        sx, sy = (wx, wy) if mode == "progressive" else (x0, y0)
        sm = int(seed_mix(seed + k))
        lx, ly = sx * np.float32(fx), sy * np.float32(fy)
        dx = fn(np.uint32(sm ^ WARP_MIX_X), lx, ly, (px, py))
        dy = fn(np.uint32(sm ^ WARP_MIX_Y), lx, ly, (px, py))
        wx, wy = wx + a * dx, wy + a * dy
        a *= gain
        if mode == "single":
            break
    return wx, wy


def pixel_grid(shape, offset=(0.0, 0.0)):
    """Coordinates of the pixel centres (float32, as the kernel computes them): x of
    column i is i + 0.5 + offset_x."""
    h, w = shape
    xs = np.arange(w, dtype=np.float32) + np.float32(0.5) + np.float32(offset[0])
    ys = np.arange(h, dtype=np.float32) + np.float32(0.5) + np.float32(offset[1])
    return np.broadcast_arrays(xs[None, :], ys[:, None])


def image(shape, *, type: str = "opensimplex2", frequency: float = 0.01, seed: int = 0,
          fractal: str = "none", octaves: int = 3, lacunarity: float = 2.0, gain: float = 0.5,
          weighted_strength: float = 0.0, ping_pong_strength: float = 2.0,
          warp: str = "none", warp_type: str = "opensimplex2", warp_amp: float = 30.0,
          warp_frequency: float | None = None, warp_octaves: int = 3,
          tileable: bool = False, offset=(0.0, 0.0)) -> np.ndarray:
    """The image :func:`gpgpu_fx.noise` renders with the same settings, float64."""
    x, y = pixel_grid(shape, offset)
    x, y = x.astype(np.float64), y.astype(np.float64)
    n_oct = octaves if fractal != "none" else 1
    plan = lattice_plan(shape, frequency, n_oct, lacunarity, tileable)
    if warp != "none":
        wf = frequency if warp_frequency is None else warp_frequency
        w_oct = 1 if warp == "single" else warp_octaves
        wplan = lattice_plan(shape, wf, w_oct, lacunarity, tileable)
        x, y = warp_coords(warp, warp_type, x, y, wplan, seed, warp_amp, gain)
    return fractal_sum(type, x, y, plan, seed, fractal, gain, weighted_strength,
                       ping_pong_strength)
