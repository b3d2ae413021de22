"""numpy references for :func:`gpgpu_fx.cellular`: brute force over every point, and the
worst-case analysis that gives the jitter below which the 3x3 search is provably exact.

The brute force uses the same float32 arithmetic as the kernels (distances computed as
``((float)d + o) - f`` in the sample's cell frame), so it can be compared bit for bit.
"""

from __future__ import annotations

import numpy as np

from .._noise_tables import (cell_hash, cell_hash3, cell_offsets, cell_offsets3, cell_value,
                             cells_pair as _cells, cells_triple)

_F32 = np.float32


def _metric(dx: np.ndarray, dy: np.ndarray, metric: str) -> np.ndarray:
    if metric == "euclidean":
        return dx * dx + dy * dy  # squared while searching, like the kernel
    if metric == "manhattan":
        return np.abs(dx) + np.abs(dy)
    return np.maximum(np.abs(dx), np.abs(dy))


def cellular_at(samples: np.ndarray, cells, feature: str = "f1", metric: str = "euclidean",
                jitter: float = 1.0, tileable: bool = True, seed: int = 0,
                margin: int = 3, block: int = 4096) -> np.ndarray:
    """F1 / F2 / F2-F1 at ``samples`` (N x 2, cell units) by checking every point of the
    domain plus ``margin`` cells (float32 throughout). Samples must lie in the domain
    [0, cells_x) x [0, cells_y) unless ``tileable``."""
    cx, cy = _cells(cells)
    pts = np.asarray(samples, dtype=_F32)
    fl = np.floor(pts)
    f = pts - fl
    ci = fl.astype(np.int64)
    if tileable:
        ci[:, 0] %= cx
        ci[:, 1] %= cy
    elif (ci < 0).any() or (ci[:, 0] >= cx).any() or (ci[:, 1] >= cy).any():
        raise ValueError("non-tileable reference samples must lie inside the domain")
    gx = np.arange(-margin, cx + margin)
    gy = np.arange(-margin, cy + margin)
    GX, GY = np.meshgrid(gx, gy)
    GX, GY = GX.ravel(), GY.ravel()
    WX, WY = (GX % cx, GY % cy) if tileable else (GX, GY)
    off = cell_offsets((cx, cy), jitter, seed, WX, WY)
    hashes = cell_hash(seed, WX, WY)
    out = np.empty(len(pts), _F32)
    for s in range(0, len(pts), block):
        sl = slice(s, s + block)
        dcx = (GX[None, :] - ci[sl, 0:1]).astype(_F32)
        dcy = (GY[None, :] - ci[sl, 1:2]).astype(_F32)
        dx = (dcx + off[None, :, 0]) - f[sl, 0:1]
        dy = (dcy + off[None, :, 1]) - f[sl, 1:2]
        out[sl] = _features(_metric(dx, dy, metric), metric, feature, hashes)
    return out


def _features(d: np.ndarray, metric: str, feature: str, hashes: np.ndarray) -> np.ndarray:
    """Feature of each row of distances d (samples x points; squared for euclidean)."""
    two = np.partition(d, 1, axis=1)[:, :2]
    f1, f2 = two.min(axis=1), two.max(axis=1)
    if feature == "cell":
        return cell_value(hashes[np.argmin(d, axis=1)])
    if metric == "euclidean":
        f1, f2 = np.sqrt(f1), np.sqrt(f2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(f2 > 0, f1 / np.where(f2 > 0, f2, 1), _F32(0))
    return {"f1": f1, "f2": f2, "f2-f1": f2 - f1, "f1+f2": f1 + f2, "f1*f2": f1 * f2,
            "f1/f2": ratio}[feature].astype(_F32)


def cellular3_at(samples: np.ndarray, cells, feature: str = "f1", metric: str = "euclidean",
                 jitter: float = 1.0, tileable: bool = True, seed: int = 0, margin: int = 4,
                 block: int = 2048) -> np.ndarray:
    """3D cellular feature at ``samples`` (N x 3, cell units) by checking every point of
    the domain plus ``margin`` cells, float32 like the kernel."""
    cx, cy, cz = cells_triple(cells)
    pts = np.asarray(samples, dtype=_F32)
    fl = np.floor(pts)
    f = pts - fl
    ci = fl.astype(np.int64)
    n = np.array([cx, cy, cz])
    if tileable:
        ci %= n
    elif (ci < 0).any() or (ci >= n).any():
        raise ValueError("non-tileable reference samples must lie inside the domain")
    G = np.meshgrid(*(np.arange(-margin, c + margin) for c in (cx, cy, cz)), indexing="ij")
    G = [g.ravel() for g in G]
    W = [g % c for g, c in zip(G, (cx, cy, cz))] if tileable else G
    off = cell_offsets3(jitter, seed, *W)
    hashes = cell_hash3(seed, *W)
    out = np.empty(len(pts), _F32)
    for s in range(0, len(pts), block):
        sl = slice(s, s + block)
        dd = [((G[a][None, :] - ci[sl, a:a + 1]).astype(_F32) + off[None, :, a]) - f[sl, a:a + 1]
              for a in range(3)]
        if metric == "euclidean":
            d = dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2]
        elif metric == "manhattan":
            d = np.abs(dd[0]) + np.abs(dd[1]) + np.abs(dd[2])
        else:
            d = np.maximum(np.maximum(np.abs(dd[0]), np.abs(dd[1])), np.abs(dd[2]))
        out[sl] = _features(d, metric, feature, hashes)
    return out


def pixel_centres(shape, cells) -> np.ndarray:
    """Sample positions of an H x W texture, (H*W) x 2, the kernel's float32 formula."""
    h, w = shape
    cx, cy = _cells(cells)
    x = (np.arange(w, dtype=_F32) + _F32(0.5)) * _F32(cx / w)
    y = (np.arange(h, dtype=_F32) + _F32(0.5)) * _F32(cy / h)
    X, Y = np.meshgrid(x, y)
    return np.stack([X.ravel(), Y.ravel()], axis=-1)


def cellular(shape, cells, feature="f1", metric="euclidean", jitter=1.0, tileable=True,
             seed=0, normalize=True) -> np.ndarray:
    """The texture :func:`gpgpu_fx.cellular` renders, by brute force."""
    v = cellular_at(pixel_centres(shape, cells), cells, feature, metric, jitter, tileable, seed)
    v = v.reshape(shape)
    if normalize:
        lo, hi = v.min(), v.max()
        v = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    return v.astype(_F32)


# -- worst-case analysis of the 3x3 search ------------------------------------------------

def _box_far_near(s: np.ndarray, d: np.ndarray, half: float, metric: str):
    """Farthest and nearest distance from samples s (M x 2) to the box of half-width
    ``half`` around the centre of cell offset d (2,)."""
    c = d + 0.5
    lo, hi = c - half, c + half
    far = np.maximum(np.abs(s - lo), np.abs(s - hi))
    near = np.maximum(np.maximum(lo - s, s - hi), 0.0)
    return _metric(far[:, 0], far[:, 1], metric), _metric(near[:, 0], near[:, 1], metric)


def worst_margin(half: float, metric: str, feature: str, n: int = 121) -> float:
    """min over samples s in the cell of (nearest ring-2 box distance) - (k-th smallest
    farthest 3x3 box distance), k = 1 for F1, 2 for F2 (squared for euclidean). The 3x3
    search is exact for every placement of the points iff this is >= 0: each cell's point
    ranges over its own box independently, so the worst case is attained."""
    t = np.linspace(0.0, 1.0, n)
    S = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2)
    fars = []
    near_ring = np.full(len(S), np.inf)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            far, near = _box_far_near(S, np.array([dx, dy], float), half, metric)
            if max(abs(dx), abs(dy)) <= 1:
                fars.append(far)
            else:
                near_ring = np.minimum(near_ring, near)
    fars = np.sort(np.stack(fars, 1), axis=1)
    k = 0 if feature == "f1" else 1
    return float((near_ring - fars[:, k]).min())


def critical_jitter(metric: str, feature: str, tol: float = 2e-5) -> float:
    """Largest jitter (up to 1) for which the 3x3 search is exact for every point
    placement (bisection on :func:`worst_margin`; ``f2-f1`` needs both F1 and F2)."""
    feats = ("f1", "f2") if feature == "f2-f1" else (feature,)

    def ok(j: float) -> bool:
        return all(worst_margin(j / 2, metric, f) >= -1e-12 for f in feats)

    if ok(1.0):
        return 1.0
    lo, hi = 0.0, 1.0
    while hi - lo > tol:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def disk_margin(feature: str = "f1", n: int = 401) -> tuple[float, tuple[float, float]]:
    """Disk form of the analysis (points within radius rho of their cell centres, as in
    FastNoise Lite), euclidean: min over samples s of (distance to the nearest ring-2
    centre) - (k-th smallest distance to the 9 inner centres), and the sample attaining it.
    3x3 is exact for every placement iff 2 rho <= this."""
    t = np.linspace(0.0, 1.0, n)
    S = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2)
    inner, ring = [], np.full(len(S), np.inf)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            d = np.hypot(S[:, 0] - dx - 0.5, S[:, 1] - dy - 0.5)
            if max(abs(dx), abs(dy)) <= 1:
                inner.append(d)
            else:
                ring = np.minimum(ring, d)
    kth = np.sort(np.stack(inner, 1), axis=1)[:, 0 if feature == "f1" else 1]
    m = ring - kth
    i = int(np.argmin(m))
    return float(m[i]), (float(S[i, 0]), float(S[i, 1]))
