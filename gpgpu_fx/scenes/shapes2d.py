"""Analytic 2D shapes: aliased images and supersampled ground truth of the same scene.

A shape is an inside test ``f(x, y) -> bool`` on continuous image coordinates (pixel
``(i, j)`` covers ``[j, j+1] x [i, i+1]``, x to the right, y down). The aliased image
takes one sample at each pixel centre; the ground truth is an 8 x 8 supersampled box
filter over each pixel. The set used by the MLAA tests and benchmark has half-plane
wedges at angles from 2 to 88 degrees, circles of several radii and thin lines 0.5-2 px
wide at several angles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

Inside = Callable[[np.ndarray, np.ndarray], np.ndarray]

WEDGE_ANGLES = (2.0, 5.0, 10.0, 18.0, 27.0, 35.0, 45.0, 55.0, 63.0, 72.0, 80.0, 88.0)
CIRCLE_RADII = (3.0, 6.5, 12.0, 25.0, 40.0)
LINE_WIDTHS = (0.5, 1.0, 1.5, 2.0)
LINE_ANGLES = (7.0, 30.0, 60.0)
HIGH_CONTRAST = ((240, 200, 40), (20, 40, 90))
# RGB differences 18, 14, 12 (8-bit BT.601 luma 15): found by the colour rule at threshold 16,
# missed by the luma rule and at threshold 32
LOW_CONTRAST = ((128, 138, 120), (110, 124, 108))


def half_plane(angle_deg: float, cx: float, cy: float) -> Inside:
    """Points below (y larger than) the line through (cx, cy) at ``angle_deg`` from the x axis."""
    t = np.radians(angle_deg)
    nx, ny = -np.sin(t), np.cos(t)  # normal pointing "down" for small angles
    return lambda x, y: (x - cx) * nx + (y - cy) * ny > 0


def wedge(angle_deg: float, cx: float, cy: float) -> Inside:
    """A wedge with its apex at (cx, cy) between the x axis and ``angle_deg`` (both
    its edges are half-plane boundaries; the apex adds a corner)."""
    t = np.radians(angle_deg)
    return lambda x, y: ((y - cy) < 0) & ((x - cx) * np.sin(t) + (y - cy) * np.cos(t) > 0)


def disc(radius: float, cx: float, cy: float) -> Inside:
    return lambda x, y: (x - cx) ** 2 + (y - cy) ** 2 < radius * radius


def ellipse(a: float, b: float, angle_deg: float, cx: float, cy: float) -> Inside:
    """Ellipse with semi-axes a (along angle_deg) and b, centred at (cx, cy)."""
    t = np.deg2rad(angle_deg)
    ct, st = np.cos(t), np.sin(t)

    def f(x, y):
        u = (x - cx) * ct + (y - cy) * st
        v = -(x - cx) * st + (y - cy) * ct
        return (u / a) ** 2 + (v / b) ** 2 <= 1.0

    return f


def line(width: float, angle_deg: float, cx: float, cy: float, length: float) -> Inside:
    """A thin bar ``width`` wide and ``length`` long centred on (cx, cy)."""
    t = np.radians(angle_deg)
    ux, uy = np.cos(t), np.sin(t)

    def f(x, y):
        dx, dy = x - cx, y - cy
        along = dx * ux + dy * uy
        across = -dx * uy + dy * ux
        return (np.abs(across) < 0.5 * width) & (np.abs(along) < 0.5 * length)

    return f


def rasterize(inside: Inside, height: int, width: int, samples: int = 1,
              offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Coverage in [0, 1]: ``samples`` x ``samples`` box-filter samples per pixel
    (1 = one sample at the pixel centre). ``offset`` shifts the scene (pixels, x, y)."""
    s = (np.arange(samples) + 0.5) / samples
    cov = np.zeros((height, width), np.float64)
    ys = np.arange(height, dtype=np.float64)[:, None]
    xs = np.arange(width, dtype=np.float64)[None, :]
    for sy in s:
        for sx in s:
            cov += inside(xs + sx - offset[0], ys + sy - offset[1])
    return cov / (samples * samples)


@dataclass
class ShapeScene:
    """One shape: aliased and ground-truth RGBA8 images (and the coverage they came from)."""

    name: str
    kind: str
    aliased: np.ndarray
    truth: np.ndarray
    coverage: np.ndarray


def colorize(cov: np.ndarray, fg=HIGH_CONTRAST[0], bg=HIGH_CONTRAST[1], dtype=np.uint8) -> np.ndarray:
    """Coverage to an RGBA image mixing ``fg`` over ``bg`` (uint8 rounded, or float 0-1)."""
    fg_, bg_ = np.asarray(fg, np.float64), np.asarray(bg, np.float64)
    rgb = bg_ + cov[..., None] * (fg_ - bg_)
    if dtype == np.uint8:
        rgb = np.clip(np.round(rgb), 0, 255)
        alpha = np.full(cov.shape + (1,), 255.0)
        return np.concatenate([rgb, alpha], axis=2).astype(np.uint8)
    alpha = np.ones(cov.shape + (1,))
    return np.concatenate([rgb / 255.0, alpha], axis=2).astype(dtype)


def render(name: str, inside: Inside, size: int, kind: str = "", ss: int = 8,
           offset: tuple[float, float] = (0.0, 0.0), dtype=np.uint8,
           colors=HIGH_CONTRAST) -> ShapeScene:
    """Aliased (pixel-centre sample) and ground truth (``ss`` x ``ss`` box) of one shape,
    ``colors`` = (foreground, background) RGB on 0-255."""
    al = rasterize(inside, size, size, 1, offset)
    gt = rasterize(inside, size, size, ss, offset)
    fg, bg = colors
    return ShapeScene(name, kind, colorize(al, fg, bg, dtype), colorize(gt, fg, bg, dtype), gt)


def shapes(size: int = 96, quick: bool = False, dtype=np.uint8, colors=HIGH_CONTRAST) -> list[ShapeScene]:
    """The shapes set: half-plane wedges at 2-88 degrees through the centre, circles,
    thin lines. ``quick`` keeps a representative third."""
    c = size / 2 + 0.137  # off the pixel grid, so edges do not line up with centres
    angles = WEDGE_ANGLES[::3] if quick else WEDGE_ANGLES
    radii = CIRCLE_RADII[1::2] if quick else CIRCLE_RADII
    widths = LINE_WIDTHS[1::2] if quick else LINE_WIDTHS
    out = []
    for a in angles:
        out.append(render(f"wedge {a:g} deg", half_plane(a, c, c + 0.29), size, "wedge", dtype=dtype, colors=colors))
    for r in radii:
        r_ = min(r, 0.45 * size)
        out.append(render(f"circle r={r_:g}", disc(r_, c, c - 0.071), size, "circle", dtype=dtype, colors=colors))
    for wdt in widths:
        for a in LINE_ANGLES:
            out.append(render(f"line {wdt:g}px {a:g} deg", line(wdt, a, c, c, 0.8 * size), size, "line",
                              dtype=dtype, colors=colors))
    return out


def polygon(points) -> Inside:
    """Inside test of a convex polygon (vertices in either order)."""
    pts = [(float(a), float(b)) for a, b in points]

    def f(x, y):
        pos = np.ones(np.broadcast(x, y).shape, bool)
        neg = pos.copy()
        for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1]):
            cr = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
            pos &= cr > 0
            neg &= cr < 0
        return pos | neg

    return f


def rotated_rect(cx: float, cy: float, w: float, h: float, angle_deg: float) -> Inside:
    """A ``w`` x ``h`` rectangle centred on (cx, cy), rotated by ``angle_deg``."""
    t = np.radians(angle_deg)
    c, s = np.cos(t), np.sin(t)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    return polygon([(cx + c * a - s * b, cy + s * a + c * b) for a, b in corners])


def union(*parts: Inside) -> Inside:
    def f(x, y):
        acc = np.zeros(np.broadcast(x, y).shape, bool)
        for p in parts:
            acc |= p(x, y)
        return acc

    return f


def intersection(*parts: Inside) -> Inside:
    def f(x, y):
        acc = np.ones(np.broadcast(x, y).shape, bool)
        for p in parts:
            acc &= p(x, y)
        return acc

    return f


# 5 x 7 glyph bitmaps (a made-up blocky font): strokes one cell wide
GLYPHS = {
    "A": ("01110", "10001", "10001", "11111", "10001", "10001", "10001"),
    "K": ("10001", "10010", "10100", "11000", "10100", "10010", "10001"),
    "M": ("10001", "11011", "10101", "10101", "10001", "10001", "10001"),
    "S": ("01111", "10000", "10000", "01110", "00001", "00001", "11110"),
    "X": ("10001", "10001", "01010", "00100", "01010", "10001", "10001"),
    "Z": ("11111", "00001", "00010", "00100", "01000", "10000", "11111"),
    "4": ("00010", "00110", "01010", "10010", "11111", "00010", "00010"),
}


def glyphs(text: str, x0: float, y0: float, cell: float, angle_deg: float = 0.0) -> Inside:
    """Blocky text: each glyph cell a ``cell``-sized square (on the pixel grid when
    ``cell`` and the origin are whole numbers and the angle is 0), rotated about (x0, y0)."""
    t = np.radians(angle_deg)
    c, s = np.cos(t), np.sin(t)
    cells = [(6 * k + j, i) for k, ch in enumerate(text) for i, row in enumerate(GLYPHS[ch])
             for j, v in enumerate(row) if v == "1"]
    cj = np.array([a for a, _ in cells], np.float64)
    ci = np.array([b for _, b in cells], np.float64)

    def f(x, y):
        dx, dy = x - x0, y - y0
        u, v = (c * dx + s * dy) / cell, (-s * dx + c * dy) / cell
        acc = np.zeros(np.broadcast(x, y).shape, bool)
        for a, b in zip(cj, ci):
            acc |= (u >= a) & (u < a + 1) & (v >= b) & (v < b + 1)
        return acc

    return f


# colour pairs of the validation set (foreground, background), other than the shapes set's
VALIDATION_COLORS = (((250, 250, 250), (10, 10, 10)), ((200, 30, 30), (235, 235, 220)),
                     ((30, 60, 160), (150, 150, 150)), ((60, 200, 90), (40, 20, 60)))


def validation(size: int = 96) -> list[ShapeScene]:
    """A held-out set for MLAA, built from other shapes than :func:`shapes`: half-planes
    and 1 px lines at other angles, other colours, circles of other radii and centres,
    ellipses, rotated and on-grid rectangles, clipped shapes, blocky glyphs (on the grid,
    where any change is damage, and rotated), crossing lines and a checkerboard. Kinds:
    wedge, circle, ellipse, line, crossing, corner, glyph, exact (aliased equals truth)."""
    c = size / 2 + 0.213
    cols = VALIDATION_COLORS
    out = []

    def add(name, inside, kind, k):
        out.append(render(name, inside, size, kind, colors=cols[k % len(cols)]))

    for k, a in enumerate((13.0, 40.0, 50.0, 67.0, 85.0)):
        add(f"half-plane {a:g} deg", half_plane(a, c, c - 0.17), "wedge", k)
    for k, r in enumerate((4.5, 9.0, 18.0, 33.0)):
        add(f"circle r={r:g}", disc(r, c + 0.31, c + 0.44), "circle", k + 1)
    for k, (r, dx, dy) in enumerate(((2.5, -0.37, 0.12), (7.5, 0.08, -0.29), (14.0, -0.45, -0.06), (28.0, 0.21, 0.37))):
        add(f"circle r={r:g} at +({dx:g}, {dy:g})", disc(r, c + dx, c + dy), "circle", k + 2)
    for k, (a, b, ang) in enumerate(((38.0, 14.0, 20.0), (22.0, 9.0, 65.0), (11.0, 5.5, 0.0), (30.0, 25.0, 40.0))):
        add(f"ellipse {a:g}x{b:g} at {ang:g} deg", ellipse(a, b, ang, c - 0.13, c + 0.27), "ellipse", k)
    for k, (wd, a) in enumerate(((1.0, 3.0), (1.0, 15.0), (1.0, 40.0), (1.0, 50.0), (1.0, 80.0),
                                 (0.75, 20.0), (1.25, 50.0), (3.0, 22.0))):
        add(f"line {wd:g}px {a:g} deg", line(wd, a, c, c, 0.8 * size), "line", k + 2)
    add("lines crossing 1px 20/110 deg", union(line(1.0, 20.0, c, c, 0.8 * size),
                                               line(1.0, 110.0, c, c, 0.8 * size)), "crossing", 0)
    add("lines crossing 1px 45/135 deg", union(line(1.0, 45.0, c, c, 0.8 * size),
                                               line(1.0, 135.0, c, c, 0.8 * size)), "crossing", 1)
    add("lines crossing 2px 0/90 deg", union(line(2.0, 0.0, c, c, 0.8 * size),
                                             line(2.0, 90.0, c, c, 0.8 * size)), "crossing", 2)
    add("rotated square 25 deg", rotated_rect(c, c, 0.5 * size, 0.5 * size, 25.0), "corner", 3)
    add("rotated rectangle 40 deg", rotated_rect(c, c, 0.6 * size, 0.25 * size, 40.0), "corner", 0)
    add("triangle", polygon([(0.2 * size, 0.8 * size), (0.5 * size + 0.3, 0.15 * size), (0.85 * size, 0.7 * size)]),
        "corner", 1)
    add("half-disc (clipped)", intersection(disc(0.35 * size, c, c), half_plane(0.0, c, c)), "corner", 2)
    add("disc clipped by a 30 deg edge", intersection(disc(0.35 * size, c, c), half_plane(30.0, c, c - 5.1)),
        "corner", 3)
    add("glyphs rotated 12 deg", glyphs("AKMS", 8.3, 30.2, 3.5, 12.0), "glyph", 0)
    add("glyphs rotated 3 deg", glyphs("XZ4", 10.1, 24.7, 4.0, 3.0), "glyph", 1)
    add("glyphs on the grid", glyphs("AKMS", 8, 30, 3), "exact", 2)
    add("glyphs on the grid, 1 px strokes", glyphs("XZ4M", 6, 30, 1), "exact", 3)
    add("rectangles on the grid", union(polygon([(10, 10), (10, 40), (50, 40), (50, 10)]),
                                        polygon([(60, 55), (60, 58), (90, 58), (90, 55)]),
                                        polygon([(20, 60), (20, 90), (21, 90), (21, 60)])), "exact", 0)
    add("checkerboard 8 px", lambda x, y: ((np.floor(x / 8) + np.floor(y / 8)) % 2) == 0, "exact", 1)
    add("strokes on the grid, 2 px", union(polygon([(12, 12), (12, 14), (60, 14), (60, 12)]),
                                           polygon([(12, 14), (12, 50), (14, 50), (14, 14)]),
                                           polygon([(30, 30), (30, 32), (32, 32), (32, 30)]),
                                           polygon([(70, 20), (70, 80), (72, 80), (72, 20)]),
                                           polygon([(40, 70), (40, 72), (64, 72), (64, 70)])), "exact", 2)
    return out


def composite_scene(size: int = 128) -> Inside:
    """Several shapes in one frame (for pan sequences)."""
    parts = [
        half_plane(12.0, 0.5 * size, 0.3 * size),
        disc(0.18 * size, 0.3 * size, 0.65 * size),
        line(1.2, 33.0, 0.65 * size, 0.7 * size, 0.5 * size),
        wedge(60.0, 0.55 * size, 0.95 * size),
    ]

    def f(x, y):
        acc = np.zeros(np.broadcast(x, y).shape, bool)
        for p in parts:
            acc ^= p(x, y)
        return acc

    return f
