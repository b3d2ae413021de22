"""Seeded random analytic scenes with ray-traced ambient occlusion: a validation set of
geometries SSAO was not fitted to.

A scene is a floor and a few primitives of :mod:`gpgpu_fx.scenes.gbuffer` (spheres,
oriented boxes, capped cylinders, infinite planes as walls and ceilings) laid out by one
of five generators, the *kinds*:

``clutter``
    spheres, boxes (turned, sometimes tipped) and cylinders (standing or lying) resting
    on the floor, often touching: contact creases and concave edges;
``floating``
    objects hovering above the floor at gaps from 0.05 to 1.5 times their size (the first
    within the rays' reach), sometimes before a wall: the screen cannot tell how thick
    the occluder is;
``thin``
    rows of thin posts near a wall, rails and thin slabs: thin occluders;
``corner``
    two walls meeting at 60-135 degrees on the floor, sometimes under a ceiling (an
    interior), with boxes and a sphere pushed into the corner: concave corners;
``mixed``
    some of each.

Each scene has an object size ``size`` (a typical object's diameter, world units, drawn
from 0.5 to 2 so that absolute scale varies too) and a ray length ``ray_len`` from 0.25
to 5 times that size (log-uniform, spread evenly over a family's scenes), and is seen by a
random pinhole camera (field of view 35-70 degrees, elevation 8-55 degrees, any
azimuth from which the scene's walls face the camera).

Scenes come in *splits* whose seeds never overlap, so a calibration fits on one split (or
on some kinds) and reports on another made of different geometries, not re-renders of
the same ones: ``cases("fit")``, ``cases("validation")``, each ``per_kind`` scenes of each
kind. :func:`sphere_on_plane_case` is the named validation scene of issue 14: a sphere
of radius r resting on a plane with rays 3.3 r long, where the floor's AO has the closed
form 1 - r^3 / (x^2 + r^2)^1.5 (see there for where it holds).

Truth convention: **AO 1 = open, 0 = fully occluded** (Cycles' AO pass), background 1, as
:func:`gbuffer.trace_ao` and the closed forms give it.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import gbuffer as gb
from .gbuffer import BOX, CYLINDER, PLANE, SPHERE, Camera, Scene

KINDS = ("clutter", "floating", "thin", "corner", "mixed")
SPLITS = ("fit", "validation")
RAY_RATIO = (0.25, 5.0)      # ray length / object size, log-uniform between these
SIZE_RANGE = (0.5, 2.0)      # object size, world units, log-uniform
SPHERE_ON_PLANE_RATIO = 3.3  # the named validation scene's ray length / sphere radius

Obj = tuple[int, dict]


@dataclass(frozen=True)
class Layout:
    """A scene before rendering: world-space objects (y up, floor y = 0), camera, object
    size and ray length."""

    name: str
    kind: str
    split: str
    index: int
    objects: tuple[Obj, ...]
    camera: Camera
    size: float
    ray_len: float

    @property
    def ray_ratio(self) -> float:
        return self.ray_len / self.size


@dataclass(frozen=True)
class Case:
    """A rendered scene with its ground truth.

    ``scene`` holds the view-space and world-space G-buffers (see :class:`gbuffer.Scene`);
    ``truth`` is the ray-traced AO with rays of ``ray_len`` (H x W float32, 1 = open,
    background 1); ``closed_form`` is the exact AO where a closed form holds (NaN
    elsewhere) or None. Compare over ``mask`` (the foreground).
    """

    name: str
    kind: str
    split: str
    scene: Scene
    ray_len: float
    size: float
    truth: np.ndarray
    closed_form: np.ndarray | None = None

    @property
    def mask(self) -> np.ndarray:
        return self.scene.valid

    @property
    def ray_ratio(self) -> float:
        return self.ray_len / self.size


# -- primitives in world space ------------------------------------------------------------
def _rot_y(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _sphere(c, r) -> Obj:
    return SPHERE, dict(center=tuple(map(float, c)), radius=float(r))


def _box(c, half, axes=None) -> Obj:
    axes = np.eye(3) if axes is None else np.asarray(axes, float)
    return BOX, dict(center=tuple(map(float, c)), half=tuple(map(float, half)),
                     axes=[tuple(map(float, a)) for a in axes])


def _cyl(c, r, half_length, axis) -> Obj:
    return CYLINDER, dict(center=tuple(map(float, c)), radius=float(r),
                          half_length=float(half_length), axis=tuple(map(float, axis)))


def _plane(point, normal) -> Obj:
    n = np.asarray(normal, float)
    return PLANE, dict(point=tuple(map(float, point)), normal=tuple(n / np.linalg.norm(n)))


FLOOR = _plane((0, 0, 0), (0, 1, 0))


def _resting(rng: np.random.Generator, s: float, x: float, z: float) -> Obj:
    """A random sphere, box or cylinder of size about ``s`` resting on the floor at (x, z)."""
    t = rng.integers(4)
    if t == 0:
        r = s * rng.uniform(0.3, 0.6)
        return _sphere((x, r, z), r)
    if t == 1:
        half = s * rng.uniform(0.2, 0.6, 3)
        axes = _rot_y(rng.uniform(0, math.pi))
        if rng.random() < 0.3:  # tipped, its lowest corner or edge on the floor
            axes = axes @ _rot_x(rng.uniform(0.2, 0.7)).T
        return _box((x, float(np.abs(axes[:, 1]) @ half), z), half, axes)
    r = s * rng.uniform(0.15, 0.4)
    hl = s * rng.uniform(0.3, 0.8)
    if t == 2:  # standing
        return _cyl((x, hl, z), r, hl, (0, 1, 0))
    yaw = rng.uniform(0, math.pi)  # lying on its side
    return _cyl((x, r, z), r, hl, (math.cos(yaw), 0.0, math.sin(yaw)))


def _scatter(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """``n`` floor positions (x, z) in a disc of radius ``spread``."""
    a = rng.uniform(0, 2 * math.pi, n)
    d = spread * np.sqrt(rng.uniform(0, 1, n))
    return np.stack([d * np.cos(a), d * np.sin(a)], 1)


# -- the kinds ------------------------------------------------------------------------------
@dataclass
class _Draft:
    """A kind's output: objects, the camera's focus and framing radius, the azimuths the
    camera may take (None: any) and a ceiling height the camera must stay under."""

    objects: list
    focus: tuple
    extent: float
    azimuths: tuple | None = None
    ceiling: float | None = None


def _clutter(rng, s, ray_len):
    n = int(rng.integers(3, 7))
    objs = [FLOOR] + [_resting(rng, s, x, z) for x, z in _scatter(rng, n, 1.3 * s)]
    return _Draft(objs, (0.0, 0.4 * s, 0.0), 2.0 * s)


def _floating(rng, s, ray_len):
    objs = [FLOOR]
    for j, (x, z) in enumerate(_scatter(rng, int(rng.integers(1, 4)), 1.2 * s)):
        o = _resting(rng, s, x, z)
        gap = s * math.exp(rng.uniform(math.log(0.05), math.log(1.5)))
        if j == 0:  # the first within the rays' reach of the floor, so something is occluded
            gap = min(gap, 0.7 * ray_len)
        p = dict(o[1])
        c = p["center"]
        p["center"] = (c[0], c[1] + gap, c[2])
        objs.append((o[0], p))
    for x, z in _scatter(rng, int(rng.integers(0, 3)), 1.8 * s):
        objs.append(_resting(rng, s, x, z))
    az = None
    if rng.random() < 0.5:  # a back wall behind the objects, facing +z
        objs.append(_plane((0, 0, -s * rng.uniform(1.2, 2.5)), (0, 0, 1)))
        az = (-1.0, 1.0)
    return _Draft(objs, (0.0, 0.6 * s, 0.0), 2.2 * s, az)


def _thin(rng, s, ray_len):
    objs = [FLOOR]
    wall_z = -s * rng.uniform(0.05, 0.8)
    if rng.random() < 0.7:
        objs.append(_plane((0, 0, wall_z - s * rng.uniform(0.0, 0.6)), (0, 0, 1)))
    k = int(rng.integers(4, 10))
    r = s * rng.uniform(0.02, 0.08)
    height = s * rng.uniform(1.0, 3.0)
    gap = s * rng.uniform(0.2, 0.6)
    xs = (np.arange(k) - (k - 1) / 2) * gap
    for x in xs:
        objs.append(_cyl((x, height / 2, wall_z + 2 * r), r, height / 2, (0, 1, 0)))
    if rng.random() < 0.5:  # a rail along the posts' tops
        objs.append(_cyl((0.0, height, wall_z + 2 * r), r, (xs[-1] - xs[0]) / 2 + r, (1, 0, 0)))
    if rng.random() < 0.6:  # a thin slab (shelf or plate) floating in front
        th = s * rng.uniform(0.02, 0.06)
        objs.append(_box((rng.uniform(-0.5, 0.5) * s, s * rng.uniform(0.2, 1.2),
                          wall_z + s * rng.uniform(0.5, 1.2)),
                         (s * rng.uniform(0.4, 0.9), th, s * rng.uniform(0.2, 0.5)),
                         _rot_y(rng.uniform(-0.4, 0.4))))
    if rng.random() < 0.5:  # a thin bar lying on the floor
        rr = s * rng.uniform(0.02, 0.06)
        yaw = rng.uniform(0, math.pi)
        objs.append(_cyl((rng.uniform(-0.5, 0.5) * s, rr, wall_z + s * rng.uniform(0.6, 1.4)),
                         rr, s * rng.uniform(0.5, 1.0), (math.cos(yaw), 0.0, math.sin(yaw))))
    extent = max(float(xs[-1] - xs[0]) / 2 + s * 0.5, height * 0.6)
    return _Draft(objs, (0.0, 0.45 * height, wall_z + 0.3 * s), extent, (-1.1, 1.1))


def _corner(rng, s, ray_len):
    """Walls x = 0 (facing +x) and a second through the z axis at interior angle alpha,
    on the floor; the scene lies in the wedge between them."""
    alpha = math.radians(rng.uniform(60, 135))
    n2 = (-math.cos(alpha), 0.0, math.sin(alpha))
    bis = np.array([math.sin(alpha / 2), 0.0, math.cos(alpha / 2)])
    objs = [FLOOR, _plane((0, 0, 0), (1, 0, 0)), _plane((0, 0, 0), n2)]
    room = rng.random() < 0.4
    ceiling = s * rng.uniform(2.0, 3.5)
    if room:
        objs.append(_plane((0, ceiling, 0), (0, -1, 0)))
    u1 = np.array([0.0, 0.0, 1.0])                              # along wall 1's face
    u2 = np.array([math.sin(alpha), 0.0, math.cos(alpha)])      # along wall 2's face
    # a box pushed against wall 1 (a step: concave edges with wall and floor)
    half = s * rng.uniform(0.2, 0.5, 3)
    along = s * rng.uniform(0.5, 1.5)
    objs.append(_box(u1 * along + np.array([half[0], half[1], 0.0]), half))
    # something in the corner itself
    d = s * rng.uniform(0.4, 0.8)
    if rng.random() < 0.5:
        r = s * rng.uniform(0.2, 0.45)
        objs.append(_sphere(bis * (r / math.sin(alpha / 2)) + np.array([0, r, 0]), r))
    else:
        r = s * rng.uniform(0.1, 0.3)
        hl = s * rng.uniform(0.4, 1.0)
        objs.append(_cyl(bis * d + np.array([0, hl, 0]), r, hl, (0, 1, 0)))
    if rng.random() < 0.6:  # another object along wall 2
        c = u2 * s * rng.uniform(0.8, 1.8) + bis * s * 0.5
        objs.append(_resting(rng, s, c[0], c[2]))
    yaw_b = math.atan2(bis[0], bis[2])
    spread = alpha / 2 * 0.7
    extent = 1.6 * s
    return _Draft(objs, tuple(bis * 0.8 * s + np.array([0, 0.5 * s, 0])), extent,
                  (yaw_b - spread, yaw_b + spread), ceiling if room else None)


def _mixed(rng, s, ray_len):
    objs = [FLOOR]
    az = None
    if rng.random() < 0.6:
        objs.append(_plane((0, 0, -s * rng.uniform(1.0, 2.0)), (0, 0, 1)))
        az = (-1.0, 1.0)
    for x, z in _scatter(rng, int(rng.integers(1, 4)), 1.2 * s):
        objs.append(_resting(rng, s, x, z))
    x, z = _scatter(rng, 1, 1.0 * s)[0]
    r = s * rng.uniform(0.25, 0.5)
    objs.append(_sphere((x, r + s * rng.uniform(0.05, 0.8), z), r))
    r = s * rng.uniform(0.02, 0.08)
    hl = s * rng.uniform(0.5, 1.2)
    for x, z in _scatter(rng, int(rng.integers(1, 4)), 1.3 * s):
        objs.append(_cyl((x, hl, z), r, hl, (0, 1, 0)))
    # two boxes forming an L on the floor: a concave vertical edge between them
    h = s * rng.uniform(0.2, 0.6)
    base = np.array([rng.uniform(-1, 1) * s, 0.0, rng.uniform(-1, 1) * s])
    R = _rot_y(rng.uniform(0, math.pi))
    a, b = s * rng.uniform(0.3, 0.7), s * rng.uniform(0.1, 0.25)
    objs.append(_box(base + R.T @ np.array([a, h, b]), (a, h, b), R))
    objs.append(_box(base + R.T @ np.array([b, h, 2 * b + a]), (b, h, a), R))
    return _Draft(objs, (0.0, 0.5 * s, 0.0), 2.2 * s, az)


_KIND_FN = dict(clutter=_clutter, floating=_floating, thin=_thin, corner=_corner, mixed=_mixed)


# -- cameras ------------------------------------------------------------------------------
def _inside(obj: Obj, p: np.ndarray, margin: float) -> bool:
    """Whether point ``p`` is within ``margin`` of the inside of a solid (or behind a plane)."""
    kind, q = obj
    if kind == PLANE:
        return float(np.dot(np.asarray(q["normal"]), p - np.asarray(q["point"]))) < margin
    c = p - np.asarray(q["center"])
    if kind == SPHERE:
        return float(np.linalg.norm(c)) < q["radius"] + margin
    if kind == BOX:
        loc = np.asarray(q["axes"]) @ c
        return bool(np.all(np.abs(loc) < np.asarray(q["half"]) + margin))
    ax = np.asarray(q["axis"])
    along = float(c @ ax)
    return abs(along) < q["half_length"] + margin and \
        float(np.linalg.norm(c - along * ax)) < q["radius"] + margin


def _camera(rng, focus, extent, az_range, objs, s, ceiling=None) -> Camera:
    """A random camera looking at ``focus`` from outside every object, framing a sphere of
    radius ``extent`` about it, with solids on at least 4% of a coarse probe frame; redrawn
    (same generator) until valid."""
    focus = np.asarray(focus, float)
    for _ in range(200):
        fov = rng.uniform(35.0, 70.0)
        el = math.radians(rng.uniform(8.0, 55.0))
        az = rng.uniform(*az_range) if az_range else rng.uniform(-math.pi, math.pi)
        dist = extent / math.sin(math.radians(fov) / 2) * rng.uniform(0.75, 1.3)
        if ceiling is not None:  # inside a room: stay under the ceiling
            dist = min(dist, (0.9 * ceiling - focus[1]) / max(math.sin(el), 1e-3))
        eye = focus + dist * np.array([math.cos(el) * math.sin(az), math.sin(el),
                                       math.cos(el) * math.cos(az)])
        if eye[1] < 0.1 * s or any(_inside(o, eye, 0.05 * s) for o in objs):
            continue
        jitter = rng.normal(0, 0.15 * extent, 3)
        cam = Camera(tuple(eye), tuple(focus + jitter), float(fov))
        # the objects (not only walls and floor) must cover some of the frame
        pid = gb.render("probe", objs, cam, 48, 36).prim_id
        solid = np.array([k != PLANE for k, _ in objs] + [False])
        if solid[pid].mean() >= 0.04:
            return cam
    raise RuntimeError("random_scenes: no valid camera in 200 draws")  # never seen; a bug if so


# -- layouts, cases and sets ------------------------------------------------------------------
def layout(kind: str, index: int, *, split: str = "validation") -> Layout:
    """The scene ``index`` of ``kind`` in ``split`` (objects, camera, size, ray length),
    determined by those three alone."""
    if kind not in _KIND_FN:
        raise ValueError(f"random_scenes: unknown kind {kind!r}; kinds: {', '.join(KINDS)}")
    if split not in SPLITS:
        raise ValueError(f"random_scenes: unknown split {split!r}; splits: {', '.join(SPLITS)}")
    ss = np.random.SeedSequence([zlib.crc32(kind.encode()), SPLITS.index(split), int(index)])
    rng = np.random.default_rng(ss)
    s = math.exp(rng.uniform(*np.log(SIZE_RANGE)))
    # ray ratios spread evenly over a family's indices (golden-ratio sequence), offset per
    # kind and split so the families do not share ratios
    u = (0.5 + 0.6180339887 * index + 0.2 * KINDS.index(kind) + 0.37 * SPLITS.index(split)) % 1.0
    lo, hi = np.log(RAY_RATIO)
    ray_len = math.exp(lo + u * (hi - lo)) * s
    dr = _KIND_FN[kind](rng, s, ray_len)
    objs = dr.objects
    cam = _camera(rng, dr.focus, dr.extent, dr.azimuths, objs, s, dr.ceiling)
    return Layout(f"{split}/{kind}-{index}", kind, split, int(index), tuple(objs), cam,
                  float(s), float(ray_len))


def _open_fraction(scene: Scene, ray_len: float, spp: int, seed: int) -> np.ndarray:
    """Ray-traced AO as 1 = open (Cycles' convention), background 1."""
    return gb.trace_ao(scene, ray_len, spp=spp, seed=seed).astype(np.float32)


def render_case(lay: Layout, *, width: int = 160, height: int = 120, spp: int = 1024) -> Case:
    """Render ``lay`` to G-buffers and trace its AO (``spp`` rays a pixel, seeded by the
    layout)."""
    sc = gb.render(lay.name, list(lay.objects), lay.camera, width, height)
    seed = zlib.crc32(lay.name.encode()) & 0x7FFFFFFF
    return Case(lay.name, lay.kind, lay.split, sc, lay.ray_len, lay.size,
                _open_fraction(sc, lay.ray_len, spp, seed))


@lru_cache(maxsize=8)
def _cases(split: str, kinds: tuple[str, ...], per_kind: int, width: int, height: int,
           spp: int) -> tuple[Case, ...]:
    return tuple(render_case(layout(k, i, split=split), width=width, height=height, spp=spp)
                 for k in kinds for i in range(per_kind))


def cases(split: str = "validation", *, kinds: tuple[str, ...] | None = None, per_kind: int = 3,
          width: int = 160, height: int = 120, spp: int = 1024) -> list[Case]:
    """``per_kind`` random scenes of each of ``kinds`` (default all) in ``split``, rendered
    and traced (cached per process).

    Parameters
    ----------
    split
        ``"fit"`` or ``"validation"``: their scenes are different geometries.
    kinds
        Which generators; e.g. fit on ``("clutter", "corner")`` and report on the rest.
    per_kind
        Scenes per kind.
    width, height
        G-buffer size.
    spp
        Ray-traced samples a pixel (a square; the truth's noise is at most 0.5/sqrt(spp)).

    Returns
    -------
    list of Case
    """
    return list(_cases(split, tuple(kinds or KINDS), int(per_kind), int(width), int(height), int(spp)))


def sphere_on_plane_case(*, ratio: float = SPHERE_ON_PLANE_RATIO, width: int = 320,
                         height: int = 240, spp: int = 1024, radius: float = 1.0) -> Case:
    """A sphere of radius ``radius`` resting on a plane, rays ``ratio`` x the radius: the
    named validation scene (issue 14), camera as :func:`gbuffer.sphere_on_plane`.

    ``closed_form`` is 1 - r^3 / (x^2 + r^2)^1.5 on floor pixels at horizontal distance
    x <= ratio * r from the contact point, NaN elsewhere. There every ray that meets the
    sphere meets it within reach: from a floor point the first hit along a ray is at most
    the tangent length sqrt(|p - c|^2 - r^2) = x away, so capping rays at R >= x removes
    no hit and the infinite-ray form factor holds exactly.
    """
    r = float(radius)
    sc = gb.sphere_on_plane(width, height, r)
    ray_len = ratio * r
    with np.errstate(invalid="ignore"):
        exact = sc.closed_form["sphere_on_plane"](ray_len)
    name = f"sphere_on_plane_{ratio:g}x"
    return Case(name, "sphere_on_plane", "validation", sc, ray_len, 2 * r,
                _open_fraction(sc, ray_len, spp, 314159), exact.astype(np.float32))


def validation_set(*, per_kind: int = 3, width: int = 160, height: int = 120,
                   spp: int = 1024) -> list[Case]:
    """The analytic validation set: ``cases("validation")`` plus the sphere on a plane
    with rays 3.3 times its radius."""
    return cases("validation", per_kind=per_kind, width=width, height=height, spp=spp) + \
        [sphere_on_plane_case(width=width, height=height, spp=spp)]
