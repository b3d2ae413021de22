"""numpy references for :mod:`gpgpu_fx.effects.noise`.

* :func:`improved_noise`: Ken Perlin, "Improving Noise", SIGGRAPH 2002, and his Java
  reference implementation (https://mrl.cs.nyu.edu/~perlin/noise/), in float64 with the
  operations in the same order, so its values are his.
* :func:`noise2`: the 2D gradient noise of Dan Nielsen, "Moving Noise" (gamedev.net,
  2009): gradient set {(±1,±2), (±2,±1)}, each gradient scaled by a 3-bit value, from a
  gradient table that is separate from the permutation table; normalised to [-1, 1] by
  the true maximum of that gradient set (:func:`noise2_bound`).
* :func:`step_table`: the article's dynamic ("moving") noise time step on that table.

Plain numpy, written for clarity, not speed. The OpenCL kernels are tested against it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .._noise_tables import (DIR_MASK, DOWN_BIT, GRAD2, PERIOD, PERLIN_PERM, SCALE_MAX,  # noqa: F401
                             SCALE_SHIFT, hash32, octave_shift, octaves_plan, permutation,
                             static_table, table_fields)


# -- Perlin's improved noise (2002), in his operation order --------------------------------
def fade(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


def lerp(t, a, b):
    return a + t * (b - a)


def grad(h, x, y, z):
    """Perlin's grad(): the low 4 bits of the hash pick one of 12 edge directions."""
    h = np.asarray(h) & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where((h & 1) == 0, u, -u) + np.where((h & 2) == 0, v, -v)


def improved_noise(x, y, z, perm: np.ndarray = PERLIN_PERM) -> np.ndarray:
    """Perlin's improved noise at float64 coordinates (broadcast), his values exactly."""
    x, y, z = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (x, y, z)))
    p = np.concatenate([perm, perm]).astype(np.int64)
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    X = fx.astype(np.int64) & 255
    Y = fy.astype(np.int64) & 255
    Z = fz.astype(np.int64) & 255
    x = x - fx
    y = y - fy
    z = z - fz
    u, v, w = fade(x), fade(y), fade(z)
    A = p[X] + Y
    AA = p[A] + Z
    AB = p[A + 1] + Z
    B = p[X + 1] + Y
    BA = p[B] + Z
    BB = p[B + 1] + Z
    return lerp(w, lerp(v, lerp(u, grad(p[AA], x, y, z), grad(p[BA], x - 1, y, z)),
                        lerp(u, grad(p[AB], x, y - 1, z), grad(p[BB], x - 1, y - 1, z))),
                lerp(v, lerp(u, grad(p[AA + 1], x, y, z - 1), grad(p[BA + 1], x - 1, y, z - 1)),
                        lerp(u, grad(p[AB + 1], x, y - 1, z - 1),
                             grad(p[BB + 1], x - 1, y - 1, z - 1))))


# -- 2D gradient noise with Moving Noise's gradient set --------------------------------------
def _corner_max(dx, dy):
    """max over the 8 gradients of g . (dx, dy) = |dx| + |dy| + max(|dx|, |dy|)."""
    ax, ay = np.abs(dx), np.abs(dy)
    return ax + ay + np.maximum(ax, ay)


def _bound_at(x, y):
    # The noise is linear in the gradients with non-negative corner weights, so its
    # maximum over all gradient choices is the weighted sum of each corner's maximum.
    u, v = fade(x), fade(y)
    return ((1 - u) * (1 - v) * _corner_max(x, y) + u * (1 - v) * _corner_max(x - 1, y)
            + (1 - u) * v * _corner_max(x, y - 1) + u * v * _corner_max(x - 1, y - 1))


@lru_cache(maxsize=1)
def noise2_argmax() -> tuple[float, float, float]:
    """(x, y, value): where in the unit cell the un-normalised 2D noise (full-scale
    gradients) reaches its largest possible value, and that value (~1.51117; the cell
    centre gives only 1.5). Dense grid, then Nelder-Mead from the best grid point."""
    from scipy.optimize import minimize

    g = np.linspace(0.0, 1.0, 401)
    gx, gy = np.meshgrid(g, g)
    b = _bound_at(gx, gy)
    j, i = np.unravel_index(np.argmax(b), b.shape)
    res = minimize(lambda p: -_bound_at(p[0], p[1]), [gx[j, i], gy[j, i]], method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-15})
    return float(res.x[0]), float(res.x[1]), float(-res.fun)


def noise2_bound() -> float:
    """The true maximum of |noise| for the gradient set {(±1,±2), (±2,±1)} (odd symmetry
    makes the minimum its negative)."""
    return noise2_argmax()[2]


def cell_index(X, Y, perm: np.ndarray) -> np.ndarray:
    """Gradient-table entry of integer lattice point (X, Y): perm[perm[X] + Y] (mod 256)."""
    X = np.asarray(X, dtype=np.int64) & 255
    Y = np.asarray(Y, dtype=np.int64) & 255
    p = perm.astype(np.int64)
    return p[(p[X] + Y) & 255]


def _gradients(entry):
    s, _, d = table_fields(entry)
    return GRAD2[d] * (s[..., None] / SCALE_MAX)


def noise2(x, y, perm: np.ndarray, table: np.ndarray, period=(0, 0), shift=(0, 0)) -> np.ndarray:
    """2D noise at (x, y) (float arrays; float32 inputs keep their float32 lattice split),
    normalised to [-1, 1]. ``period`` (px, py) wraps lattice indices (0: no wrap)."""
    x, y = np.broadcast_arrays(np.asarray(x), np.asarray(y))
    X, Y = np.floor(x), np.floor(y)
    fx = (x - X).astype(np.float64)
    fy = (y - Y).astype(np.float64)
    X = X.astype(np.int64)
    Y = Y.astype(np.int64)

    def lattice(a, p):
        return a % p if p else a

    px, py = period
    x0, x1 = lattice(X, px), lattice(X + 1, px)
    y0, y1 = lattice(Y, py), lattice(Y + 1, py)
    sx, sy = shift
    t = np.asarray(table, dtype=np.uint8)

    def corner(cx, cy, dx, dy):
        g = _gradients(t[cell_index(cx + sx, cy + sy, perm)])
        return g[..., 0] * dx + g[..., 1] * dy

    u, v = fade(fx), fade(fy)
    a = lerp(u, corner(x0, y0, fx, fy), corner(x1, y0, fx - 1, fy))
    b = lerp(u, corner(x0, y1, fx, fy - 1), corner(x1, y1, fx - 1, fy - 1))
    return lerp(v, a, b) / noise2_bound()


def pixel_coords(n: int, freq: float, offset: float) -> np.ndarray:
    """Lattice coordinates of pixel centres 0..n-1, in float32 as the kernel computes
    them: (i + 0.5 + offset) * freq."""
    i = np.arange(n, dtype=np.float32)
    return (i + np.float32(0.5) + np.float32(offset)) * np.float32(freq)


def perlin(shape, scale: float, octaves: int = 1, lacunarity: float = 2.0, gain: float = 0.5,
           seed: int = 0, tileable: bool = False, offset=(0.0, 0.0),
           table: np.ndarray | None = None) -> np.ndarray:
    """fBm of :func:`noise2` over an H x W pixel grid (pixel centres), float64."""
    h, w = shape
    perm = permutation(seed)
    table = static_table() if table is None else table
    out = np.zeros((h, w), np.float64)
    for o, (fx, fy, amp, px, py) in enumerate(octaves_plan(shape, scale, octaves, lacunarity,
                                                         gain, tileable)):
        xs = pixel_coords(w, fx, offset[0])
        ys = pixel_coords(h, fy, offset[1])
        out += amp * noise2(xs[None, :], ys[:, None], perm, table, (px, py), octave_shift(o))
    return out


# -- dynamic ("moving") noise -----------------------------------------------------------
# randomness: Chris Wellons' "lowbias32" hash, the host copy of common.h's gfx_hash32
def entry_hash(seed: int, t: int, i) -> np.ndarray:
    """Counter-based random word for table entry ``i`` at time step ``t`` (t = -1 is the
    initial state): depends on nothing but (seed, t, i)."""
    s = hash32(np.uint32(int(seed) & 0xFFFFFFFF))
    st = hash32(np.uint32(int(t) & 0xFFFFFFFF) ^ s)
    return hash32(np.asarray(i, dtype=np.uint32) ^ st)


def initial_table(seed: int) -> np.ndarray:
    """Initial dynamic gradient table: random direction, scale and change direction
    (down at scale 7, up at scale 0, so the walk 0..7..0 holds from the start)."""
    h = entry_hash(seed, -1, np.arange(256))
    d = h & 7
    s = (h >> 3) & 7
    down = (h >> 6) & 1
    down = np.where(s == SCALE_MAX, 1, np.where(s == 0, 0, down))
    return ((s << SCALE_SHIFT) | (down << 3) | d).astype(np.uint8)


def step_table(table: np.ndarray, seed: int, t: int) -> np.ndarray:
    """One time step (number ``t``): on a coin toss each entry's scale moves one unit in
    its change direction, turning at 7 and at 0; an entry whose scale is 0 after the
    step gets a newly chosen gradient direction (invisible while its scale is 0)."""
    s, down, d = (a.astype(np.int64) for a in table_fields(table))
    h = entry_hash(seed, t, np.arange(256)).astype(np.int64)
    coin = (h >> 31) & 1
    s = s + coin * np.where(down == 1, -1, 1)
    down = np.where(s == SCALE_MAX, 1, np.where(s == 0, 0, down))
    d = np.where(s == 0, (h >> 8) & 7, d)
    return ((s << SCALE_SHIFT) | (down << 3) | d).astype(np.uint8)
