"""numpy reference for :func:`gpgpu_fx.mlaa`: the same algorithm, slow and clear.

Reshetov, "Morphological Antialiasing" (HPG 2009); Intel, "MLAA: Efficiently Moving
Antialiasing from the GPU to the CPU" (2011). Every step is written out with Python
loops over edge lines and runs; the vertical pass is the horizontal one on the
transposed planes (the article's transposing optimisation, here just for clarity).
Areas are computed in float64, so weights may differ from the kernel's float32 ones by
one 1/255 step at a rounding boundary.
"""

from __future__ import annotations

import numpy as np

from .._shared import MLAA_BUMP_LENGTH
from ..colour import display_referred

FLAG_H, FLAG_V = 1, 2
_LUMA = np.array([77, 150, 29])  # BT.601 in 8.8 fixed point, as the kernel


def _rgb(img: np.ndarray) -> np.ndarray:
    """H x W x 3 colour (gray replicated) as float64 on the 0-255 display scale."""
    a = img[..., None] if img.ndim == 2 else img
    rgb = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
    rgb = rgb.astype(np.float64)
    return rgb if img.dtype == np.uint8 else rgb * 255.0


def luma(img: np.ndarray) -> np.ndarray:
    """8-bit BT.601 luma the kernels use (edges="luma" and the refinement)."""
    a = img[..., None] if img.ndim == 2 else img
    rgb = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
    if img.dtype == np.uint8:
        return ((rgb.astype(np.int64) @ _LUMA + 128) >> 8).astype(np.int64)
    y = rgb.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    return np.clip((y * 255.0 + 0.5).astype(np.int64), 0, 255)


def _luma_display(img: np.ndarray) -> np.ndarray:
    if img.dtype == np.uint8:
        return luma(img).astype(np.float64)
    a = img[..., None] if img.ndim == 2 else img
    rgb = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
    return (rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])) * 255.0


def _depth_edge(a: np.ndarray, b: np.ndarray, rel: float) -> np.ndarray:
    bga = ~((a > 0) & np.isfinite(a))
    bgb = ~((b > 0) & np.isfinite(b))
    with np.errstate(invalid="ignore"):
        geo = np.abs(a - b) > rel * np.minimum(a, b)
    return np.where(bga | bgb, bga != bgb, geo)


def discontinuities(img: np.ndarray, threshold: float = 16, edges: str = "color", depth=None,
                    depth_threshold: float = 0.1) -> np.ndarray:
    """Flag plane: bit 0 where a pixel differs from the one below, bit 1 from the right."""
    h, w = img.shape[:2]
    flags = np.zeros((h, w), np.uint8)
    if edges == "depth":
        z = np.asarray(depth, np.float64).reshape(h, w)
        down = _depth_edge(z[:-1], z[1:], depth_threshold)
        right = _depth_edge(z[:, :-1], z[:, 1:], depth_threshold)
    else:
        v = _rgb(img) if edges == "color" else _luma_display(img)[..., None]
        down = (np.abs(v[:-1] - v[1:]) >= threshold).any(axis=-1)
        right = (np.abs(v[:, :-1] - v[:, 1:]) >= threshold).any(axis=-1)
    flags[:-1] |= np.where(down, FLAG_H, 0).astype(np.uint8)
    flags[:, :-1] |= np.where(right, FLAG_V, 0).astype(np.uint8)
    return flags


def segment_area(a: float, ha: float, b: float, hb: float, x: float) -> float:
    """Signed integral over pixel column [x, x+1] of the line (a, ha)-(b, hb), inside [a, b]."""
    lo, hi = max(a, x), min(b, x + 1.0)
    if hi <= lo:
        return 0.0
    s = (hb - ha) / (b - a)
    return 0.5 * ((ha + s * (lo - a)) + (ha + s * (hi - a))) * (hi - lo)


def shape_areas(x: int, x0: float, x1: float, hl: float, hr: float) -> tuple[float, float]:
    """(area above, area below) the edge line in column x for a run [x0, x1] whose ends
    sit at heights hl, hr (+-0.5 at a crossing edge's midpoint, 0 without one). Z and U
    shapes split into two L's meeting on the line at the run's midpoint."""
    a, b = float(x0), float(x1) + 1.0
    if hl and hr:
        m = 0.5 * (a + b)
        segs = [(a, hl, m, 0.0), (m, 0.0, b, hr)]
    elif hl:
        segs = [(a, hl, b, 0.0)]
    elif hr:
        segs = [(a, 0.0, b, hr)]
    else:
        segs = []
    pos = neg = 0.0
    for s in segs:
        ar = segment_area(*s, float(x))
        if s[1] + s[3] > 0:
            pos += ar
        else:
            neg -= ar
    return pos, neg


def end_height(up: bool, down: bool, refine: bool, la: int, lb: int, lt: int) -> float:
    """Height of a run end: +0.5 when the silhouette steps toward the first line, -0.5
    toward the second, 0 with no crossing edge or two (a T-junction). With ``refine``
    (the stitching refinement) the height is 0.5 s, s = (la - lb) / (lt - lb) clamped to
    [0, 1]: la the luma of the run's end pixel on the stepping line, lb of the pixel across
    the edge, lt of the stepping line's pixel at the run's middle. Binary steps keep 0.5."""
    if up == down:
        return 0.0
    hgt = 0.5
    if refine and lt != lb:
        hgt = 0.5 * min(max((la - lb) / (lt - lb), 0.0), 1.0)
    return hgt if up else -hgt


def _q255(a: float) -> int:
    return int(a * 255.0 + 0.5)


# ---- mode="fit": X junctions, corners, fitted staircases ------------------------------



class _Lines:
    """Flag and luma look-ups along the edge lines of one pass (out of range: no edge)."""

    def __init__(self, flags: np.ndarray, lum: np.ndarray, threshold: float):
        self.f, self.lum, self.thr = flags, lum, threshold
        self.nl, self.n = flags.shape

    def hf(self, line: int, x: int) -> bool:
        """This pass's edge between rows ``line`` and ``line + 1`` at column x."""
        return 0 <= line < self.nl and 0 <= x < self.n and bool(self.f[line, x] & FLAG_H)

    def vf(self, row: int, c: int) -> bool:
        """The crossing edge between columns c and c + 1 on ``row``."""
        return 0 <= row < self.nl and 0 <= c < self.n - 1 and bool(self.f[row, c] & FLAG_V)

    def split(self, line: int, c: int) -> bool:
        """An X junction at c | c + 1: both rows of the edge line cross there."""
        return self.vf(line, c) and self.vf(line + 1, c)

    def checker(self, line: int, x0: int, x1: int) -> bool:
        """A checker cell: a run of one pixel crossed on both rows at both ends (uniform
        noise, dither, checkerboards). No silhouette can be read from it: it stays as it is."""
        return x0 == x1 and self.split(line, x0 - 1) and self.split(line, x0)

    def runs(self, line: int):
        x = 0
        while x < self.n:
            if not self.hf(line, x):
                x += 1
                continue
            x0 = x
            while x + 1 < self.n and self.hf(line, x + 1) and not self.split(line, x):
                x += 1
            yield x0, x
            x += 1

    def end(self, line: int, xi: int, xb: int) -> int:
        """Kind of the run end between pixel xi (in the run) and xb (beyond): +1 / -1 a
        step toward line - 1 / line + 1 with a run beyond it, +2 / -2 a bump (a 1 px step
        with nothing beyond), 0 none (a corner, a T, an unresolved X, the border)."""
        if xb < 0 or xb >= self.n:
            return 0
        c = min(xi, xb)
        u, d = self.vf(line, c), self.vf(line + 1, c)
        if u and d:
            if not self.hf(line, xb):
                return 0  # a T: the crossing edge runs on through both rows
            # X junction, pixels A B / C D (columns c, c + 1): the diagonal of one colour
            # that is one pixel thick (differs from the pixel above A or below D) is a
            # thin line going through; its edges pair up around the other diagonal
            lu = self.lum
            main = (abs(int(lu[line, c]) - int(lu[line + 1, c + 1])) < self.thr
                    and (self.hf(line - 1, c) or self.hf(line + 1, c + 1)))
            anti = (abs(int(lu[line, c + 1]) - int(lu[line + 1, c])) < self.thr
                    and (self.hf(line - 1, c + 1) or self.hf(line + 1, c)))
            if main == anti:
                return 0
            left = xb < xi
            sg = 1 if main == left else -1
        elif u:
            sg = 1
        elif d:
            sg = -1
        else:
            return 0
        if not self.hf(line - sg, xb):
            # no run beyond the step: a corner where the crossing edge goes on past it
            # (Jimenez et al. 2012 detect corners by the same continuation), unless it
            # stops one pixel further with a stair going on beyond it there (a staircase
            # with two-pixel risers: near 45 degrees, on curves), else a bump
            r1, r2 = (line - 1, line - 2) if sg > 0 else (line + 2, line + 3)
            if self.vf(r1, c) and (self.vf(r2, c) or not self.hf(line - 2 * sg, xb)):
                return 0
            return 2 * sg
        return sg

    def far_step(self, line: int, xi: int, xb: int, sg: int, max_search: int):
        """x of the far step of the run beyond a step end when that run is a stair of the
        same staircase (its own far end steps the same way), else None."""
        ln = line - sg
        step = -1 if xb < xi else 1
        x, k = xb, 0
        while k < max_search:
            nx = x + step
            if not (0 <= nx < self.n) or not self.hf(ln, nx) or self.split(ln, min(x, nx)):
                break
            x, k = nx, k + 1
        if k >= max_search or self.end(ln, x, x + step) != sg:
            return None
        return x if step < 0 else x + 1


def _refine_factor(lines: _Lines, line: int, sg: int, inside: int, mid: int) -> float:
    """The stitching refinement of :func:`end_height` as a factor on a step's height."""
    r, o = (line, line + 1) if sg > 0 else (line + 1, line)
    la, lb, lt = int(lines.lum[r, inside]), int(lines.lum[o, inside]), int(lines.lum[r, mid])
    return 1.0 if lt == lb else min(max((la - lb) / (lt - lb), 0.0), 1.0)


def fit_heights(lines: _Lines, line: int, x0: int, x1: int, max_search: int = 64,
                refine: bool = True) -> np.ndarray | None:
    """Silhouette height above the edge line at x = x0, x0 + 0.5, ..., x1 + 1 for the run
    [x0, x1] (None when it stays straight).

    A checker cell (:meth:`_Lines.checker`) stays straight. Z (steps in opposite
    directions): the least-squares line x = p + q h through the two step midpoints
    (h = +-0.5) and, where the neighbouring stairs continue the staircase, their far step
    midpoints (h = +-1.5), so near-45 degree staircases get their slope and phase from four
    steps instead of two. L and U: from each step a line down to the edge
    line over the stair beyond it (where there is one), else over half the run (as in
    Jimenez's MLAA), a bump over at most 2 px.
    """
    if lines.checker(line, x0, x1):
        return None
    hl = lines.end(line, x0, x0 - 1)
    hr = lines.end(line, x1, x1 + 1)
    if hl == 0 and hr == 0:
        return None
    a, b = float(x0), float(x1 + 1)
    m = 0.5 * (a + b)
    xs = np.arange(2 * x0, 2 * x1 + 3, dtype=np.float64) / 2.0
    mid = (x0 + x1) // 2
    ends = []
    for e, xe, inward, xi, xb in ((hl, a, 1.0, x0, x0 - 1), (hr, b, -1.0, x1, x1 + 1)):
        sg = int(np.sign(e))
        f = lines.far_step(line, xi, xb, sg, max_search) if abs(e) == 1 else None
        s = _refine_factor(lines, line, sg, xi, mid) if (refine and sg) else 1.0
        ends.append((sg, abs(e) == 2, xe, inward, f, s))
    (sl, _, _, _, fl, _), (sr, _, _, _, fr, _) = ends
    if sl and sr and sl != sr:
        pts = [(0.5 * sl, a), (0.5 * sr, b)]
        if fl is not None:
            pts.append((1.5 * sl, float(fl)))
        if fr is not None:
            pts.append((1.5 * sr, float(fr)))
        hs = np.array([p[0] for p in pts])
        xv = np.array([p[1] for p in pts])
        hm, xm = hs.mean(), xv.mean()
        q = ((hs - hm) * (xv - xm)).sum() / ((hs - hm) ** 2).sum()
        hv = hm + (xs - xm) / q  # (the fit takes the phase: no refinement)
        return np.clip(hv, -1.0, 1.0)
    hv = np.zeros_like(xs)
    both = bool(sl and sr)
    for sg, bump, xe, inward, f, s in ends:
        if not sg:
            continue
        length = 0.5 * (b - a)
        if bump:
            length = min(length, MLAA_BUMP_LENGTH)
        if f is not None:
            length = min(abs(xe - f), length) if both else abs(xe - f)
        length = min(length, float(max_search))
        d = (xs - xe) * inward
        part = 0.5 * sg * s * np.clip(1.0 - d / length, 0.0, 1.0)
        if both:
            part = np.where((xs - m) * inward <= 0, part, 0.0)
        hv = hv + part
    return np.clip(hv, -1.0, 1.0)


def _half_areas(ha: float, hb: float) -> tuple[float, float]:
    """(above, below) area of a linear height from ha to hb over half a pixel column."""
    if ha >= 0 and hb >= 0:
        return 0.25 * (ha + hb), 0.0
    if ha <= 0 and hb <= 0:
        return 0.0, -0.25 * (ha + hb)
    t = ha / (ha - hb)
    if ha > 0:
        return 0.25 * ha * t, -0.25 * hb * (1.0 - t)
    return 0.25 * hb * (1.0 - t), -0.25 * ha * t


def fit_pass(flags: np.ndarray, lum: np.ndarray, threshold: float, max_search: int = 64,
             refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The horizontal pass of mode="fit": (wnext, wprev) in 1/255 as :func:`horizontal_weights`."""
    h, w = flags.shape
    wnext = np.zeros((h, w), np.uint8)
    wprev = np.zeros((h, w), np.uint8)
    lines = _Lines(flags, lum, threshold)
    for y in range(h - 1):
        for x0, x1 in list(lines.runs(y)):
            hv = fit_heights(lines, y, x0, x1, max_search, refine)
            if hv is None:
                continue
            for i, x in enumerate(range(x0, x1 + 1)):
                p1, n1 = _half_areas(hv[2 * i], hv[2 * i + 1])
                p2, n2 = _half_areas(hv[2 * i + 1], hv[2 * i + 2])
                wnext[y, x] = _q255(p1 + p2)
                wprev[y + 1, x] = _q255(n1 + n2)
    return wnext, wprev


def fit_weights(flags: np.ndarray, lum: np.ndarray, threshold: float, max_search: int = 64,
                refine: bool = True) -> dict[str, np.ndarray]:
    """All four weight planes of mode="fit" (the vertical pass on the transposed planes)."""
    wd, wu = fit_pass(flags, lum, threshold, max_search, refine)
    wrt, wlt = fit_pass(transpose_flags(flags), lum.T, threshold, max_search, refine)
    return {"wd": wd, "wu": wu, "wr": wrt.T.copy(), "wl": wlt.T.copy()}


def select_weights(wts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """mode="fit"'s blending weights: each pixel blends along one direction only, the one
    with the larger weight (vertical pair against horizontal pair; a tie takes half of each): the
    two passes see a 45 degree staircase alike and would count it twice (Jimenez et al.
    2012 blend one direction per pixel too). A pixel between two edges of that direction
    (a thin line) takes w^2 / (w1 + w2) from each side, so its two blends average instead
    of adding up."""
    wd, wu, wr, wl = (wts[k].astype(np.int64) for k in ("wd", "wu", "wr", "wl"))
    hv, vv = np.maximum(wd, wu), np.maximum(wr, wl)
    # a tie keeps both directions at half weight, so the result commutes with transposing
    tie = hv == vv
    wd, wu = (np.where(hv > vv, w, np.where(tie, w >> 1, 0)) for w in (wd, wu))
    wr, wl = (np.where(vv > hv, w, np.where(tie, w >> 1, 0)) for w in (wr, wl))

    def avg(p, q):
        t = p + q
        safe = np.maximum(t, 1)
        return np.where(t > 0, p * p // safe, 0), np.where(t > 0, q * q // safe, 0)

    wd, wu = avg(wd, wu)
    wr, wl = avg(wr, wl)
    return {"wd": wd.astype(np.uint8), "wu": wu.astype(np.uint8),
            "wr": wr.astype(np.uint8), "wl": wl.astype(np.uint8)}


def horizontal_weights(flags: np.ndarray, lum: np.ndarray | None, max_search: int = 64,
                       refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The horizontal pass: (wnext, wprev) in 1/255, the share each pixel takes from the
    pixel below / above across a horizontal discontinuity."""
    h, w = flags.shape
    wnext = np.zeros((h, w), np.uint8)
    wprev = np.zeros((h, w), np.uint8)
    for y in range(h - 1):
        on = (flags[y] & FLAG_H) != 0
        x = 0
        while x < w:
            if not on[x]:
                x += 1
                continue
            x0 = x
            while x < w and on[x]:
                x += 1
            x1 = x - 1
            ends = []
            for beyond, inside in ((x0 - 1, x0), (x1 + 1, x1)):
                if beyond < 0 or beyond >= w:
                    ends.append(0.0)
                    continue
                c = min(beyond, inside)  # the crossing edge is stored on the left pixel
                up = bool(flags[y, c] & FLAG_V)
                down = bool(flags[y + 1, c] & FLAG_V)
                la = lb = lt = 0
                if refine and up != down and lum is not None:
                    r, o = (y, y + 1) if up else (y + 1, y)
                    la, lb, lt = int(lum[r, inside]), int(lum[o, inside]), int(lum[r, (x0 + x1) // 2])
                ends.append(end_height(up, down, refine, la, lb, lt))
            hl, hr = ends
            if hl == 0 and hr == 0:
                continue
            for px in range(x0, x1 + 1):
                a0, a1, el, er = x0, x1, hl, hr
                if x1 - x0 + 1 > max_search:
                    if px - x0 >= max_search:
                        a0, el = px - max_search, 0.0
                    if x1 - px >= max_search:
                        a1, er = px + max_search, 0.0
                pos, neg = shape_areas(px, a0, a1, el, er)
                wnext[y, px] = _q255(pos)
                wprev[y + 1, px] = _q255(neg)
    return wnext, wprev


def transpose_flags(flags: np.ndarray) -> np.ndarray:
    """Flags of the transposed image: transpose and swap the H and V bits."""
    t = flags.T
    return (((t & FLAG_H) << 1) | ((t & FLAG_V) >> 1)).astype(np.uint8)


def weights(flags: np.ndarray, lum: np.ndarray | None, max_search: int = 64,
            refine: bool = True) -> dict[str, np.ndarray]:
    """All four weight planes: horizontal pass, then the same on the transposed planes."""
    wd, wu = horizontal_weights(flags, lum, max_search, refine)
    wrt, wlt = horizontal_weights(transpose_flags(flags), None if lum is None else lum.T,
                                  max_search, refine)
    return {"wd": wd, "wu": wu, "wr": wrt.T.copy(), "wl": wlt.T.copy()}


def blend(img: np.ndarray, wts: dict[str, np.ndarray]) -> np.ndarray:
    """out = c + sum_k w_k (n_k - c), weights in 1/255, scaled down where they sum past 1.
    uint8 in exact integer arithmetic (round half up), float in float64."""
    a = img[..., None] if img.ndim == 2 else img
    wu, wd, wl, wr = (wts[k].astype(np.int64) for k in ("wu", "wd", "wl", "wr"))
    tot = wu + wd + wl + wr
    over = tot > 255
    for wk in (wu, wd, wl, wr):
        wk[over] = wk[over] * 255 // tot[over]
    tot = wu + wd + wl + wr

    def shifted(dy: int, dx: int) -> np.ndarray:
        p = np.pad(a, ((1, 1), (1, 1), (0, 0)), mode="edge")
        h, w = a.shape[:2]
        return p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]

    num_t = np.int64 if img.dtype == np.uint8 else np.float64
    acc = (255 - tot)[..., None] * a.astype(num_t)
    for wk, (dy, dx) in ((wu, (-1, 0)), (wd, (1, 0)), (wl, (0, -1)), (wr, (0, 1))):
        acc = acc + wk[..., None] * shifted(dy, dx).astype(num_t)
    if img.dtype == np.uint8:
        out = ((acc + 127) // 255).astype(np.uint8)
    else:
        out = (acc / 255.0).astype(img.dtype)
    return out.reshape(img.shape)


def show_edges(img: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Green where H, blue where V, red where both; other pixels (and alpha) unchanged."""
    out = img.copy()
    one = 255 if img.dtype == np.uint8 else 1.0
    for f, col in ((FLAG_H, (0, one, 0)), (FLAG_V, (0, 0, one)), (FLAG_H | FLAG_V, (one, 0, 0))):
        out[flags == f, :3] = col
    return out


def mlaa(img: np.ndarray, threshold: float = 16, edges: str = "color", depth=None,
         show_edges_: bool = False, max_search: int = 64, refine: bool = True,
         depth_threshold: float = 0.1, mode: str = "fit", colorspace: str | None = None) -> np.ndarray:
    """MLAA of an H x W (x C) uint8 or float image, as :func:`gpgpu_fx.mlaa`; with a
    ``colorspace``, edges (and the luma the shapes read) come from the display-referred
    8-bit image, the blend from ``img``."""
    img = np.asarray(img)
    det = img
    if colorspace is not None and edges != "depth":
        det = display_referred(img, colorspace)
    flags = discontinuities(det, threshold, edges, depth, depth_threshold)
    if show_edges_:
        return show_edges(img, flags)
    if mode == "fit":
        return blend(img, select_weights(fit_weights(flags, luma(det), threshold, max_search, refine)))
    lum = luma(det) if refine else None
    return blend(img, weights(flags, lum, max_search, refine))
