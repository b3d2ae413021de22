"""Analytic G-buffer scenes and ground-truth ambient occlusion.

Each scene is a few primitives (infinite planes, spheres, oriented boxes, capped
cylinders) seen by a pinhole camera, rendered by exact ray casting to view-space position
/ normal buffers (camera at the origin looking down +z, x right, y down: the SSAO
convention) plus a back-face position buffer. Ground truth, as AO: the cosine-weighted open fraction of the
hemisphere, 1 = open, 0 = fully occluded (the convention of renderers' AO passes):

* closed forms, 1 minus the occluded fraction:
  - sphere of radius r resting on a plane, floor point at horizontal distance x from the
    contact point: occluded r^3 / (x^2 + r^2)^(3/2) (the sphere's form factor), for rays
    of length x or more (the longest ray that meets the sphere first there is tangent to
    it, of length x);
  - floor point at distance x from a perpendicular infinite wall, rays capped at R,
    a = x / R: occluded (acos a - a sqrt(1 - a^2)) / pi;
  - dihedral corner of interior angle alpha, infinite rays: occluded (1 + cos alpha) / 2;
* :func:`trace_ao`: Monte-Carlo ray-traced AO (``clkernels/aotrace.cl``) for any scene,
  cosine-weighted hemisphere, rays capped at R, seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..image import DeviceImage
from ..runtime import Device, get_device

SPHERE, PLANE, BOX, CYLINDER = 0, 1, 2, 3


# -- closed forms -----------------------------------------------------------------------
def sphere_on_plane_ao(x, r: float):
    """AO (open fraction) of a floor point at horizontal distance ``x`` from the contact
    point of a sphere of radius ``r``, for rays of length ``x`` or more."""
    x = np.asarray(x, np.float64)
    return 1.0 - r**3 / (x * x + r * r) ** 1.5


def wall_ao(x, ray_len: float):
    """AO (open fraction) of a floor point at distance ``x`` from a perpendicular infinite
    wall with rays capped at ``ray_len``."""
    a = np.clip(np.asarray(x, np.float64) / ray_len, 0.0, 1.0)
    return 1.0 - (np.arccos(a) - a * np.sqrt(1.0 - a * a)) / np.pi


def corner_ao(alpha_deg: float) -> float:
    """AO (open fraction) of any point on one face of an infinite dihedral corner of
    interior angle ``alpha_deg`` (infinite rays)."""
    return (1.0 - math.cos(math.radians(alpha_deg))) / 2.0


# -- scene description ------------------------------------------------------------------
@dataclass
class Camera:
    """Pinhole camera in a y-up world: position, look-at target, vertical fov (degrees)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_y: float = 50.0

    def world_to_view(self) -> tuple[np.ndarray, np.ndarray]:
        """Rotation ``Rm`` (rows: right, down, forward) and eye, so view = Rm (x - eye)."""
        eye = np.asarray(self.eye, np.float64)
        fwd = np.asarray(self.target, np.float64) - eye
        fwd /= np.linalg.norm(fwd)
        up = np.array([0.0, 1.0, 0.0])
        right = np.cross(fwd, up)
        right /= np.linalg.norm(right)
        down = np.cross(fwd, right)
        return np.stack([right, down, fwd]), eye


@dataclass
class Scene:
    """An analytic scene rendered to G-buffers (view space)."""

    name: str
    position: np.ndarray        # H x W x 3 float32, background z = inf
    normal: np.ndarray          # H x W x 3 float32, background 0
    back_position: np.ndarray   # H x W x 3 float32, nearest back face (inf where none)
    prim_id: np.ndarray         # H x W int, -1 background
    prims: np.ndarray           # N x 16 float32, view space (aotrace.cl layout)
    fov_y: float
    world_position: np.ndarray  # H x W x 3 float32, world space (y up)
    closed_form: dict = field(default_factory=dict)  # name -> fn(ray_len) -> (H x W, NaN = none)

    @property
    def depth(self) -> np.ndarray:
        return self.position[..., 2]

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.position[..., 2])


def _prim_to_view(kind: int, params: dict, Rm: np.ndarray, eye: np.ndarray) -> np.ndarray:
    q = np.zeros(16, np.float64)
    q[0] = kind
    if kind == SPHERE:
        q[1:4] = Rm @ (np.asarray(params["center"], float) - eye)
        q[4] = params["radius"]
    elif kind == PLANE:
        n = Rm @ np.asarray(params["normal"], float)
        n /= np.linalg.norm(n)
        pt = Rm @ (np.asarray(params["point"], float) - eye)
        q[1:4] = n
        q[4] = n @ pt
    elif kind == CYLINDER:
        q[1:4] = Rm @ (np.asarray(params["center"], float) - eye)
        q[4], q[5] = params["radius"], params["half_length"]
        ax = Rm @ np.asarray(params["axis"], float)
        q[7:10] = ax / np.linalg.norm(ax)
    else:
        q[1:4] = Rm @ (np.asarray(params["center"], float) - eye)
        q[4:7] = params["half"]
        axes = params.get("axes", np.eye(3))
        for a in range(3):
            q[7 + 3 * a: 10 + 3 * a] = Rm @ np.asarray(axes[a], float)
    return q


def _intersect(q: np.ndarray, d: np.ndarray):
    """Front hit t, normal, and back-face hit t of rays from the origin (view space)."""
    n_rays = d.shape[0]
    inf = np.full(n_rays, np.inf)
    kind = int(q[0])
    if kind == SPHERE:
        c, r = q[1:4], q[4]
        b = d @ c
        disc = b * b - (c @ c - r * r)
        s = np.sqrt(np.maximum(disc, 0))
        ok = disc >= 0
        t0 = np.where(ok & (b - s > 0), b - s, np.inf)
        t1 = np.where(ok & (b + s > 0), b + s, np.inf)
        p = d * t0[:, None]
        nrm = (p - c) / r
        return t0, nrm, t1
    if kind == PLANE:
        n, dd = q[1:4], q[4]
        dn = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = dd / dn
        t = np.where((t > 0) & np.isfinite(t), t, np.inf)
        nrm = np.broadcast_to(n, d.shape).copy()
        return t, nrm, inf
    if kind == CYLINDER:
        return _intersect_cylinder(q, d)
    c, he = q[1:4], q[4:7]
    axes = q[7:16].reshape(3, 3)
    tn = np.full(n_rays, -np.inf)
    tf = np.full(n_rays, np.inf)
    an = np.zeros(n_rays, int)
    sgn = np.zeros(n_rays)
    for a in range(3):
        oa = -(c @ axes[a])
        da = d @ axes[a]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (-he[a] - oa) / da
            tb = (he[a] - oa) / da
        lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
        upd = lo > tn
        an = np.where(upd, a, an)
        sgn = np.where(upd, np.where(ta < tb, -1.0, 1.0), sgn)
        tn = np.maximum(tn, lo)
        tf = np.minimum(tf, hi)
    ok = (tn <= tf) & (tn > 0)
    t = np.where(ok, tn, np.inf)
    nrm = axes[an] * sgn[:, None]
    tb_ = np.where((tn <= tf) & (tf > 0), tf, np.inf)
    return t, nrm, tb_


def _intersect_cylinder(q: np.ndarray, d: np.ndarray):
    """Capped cylinder (centre, radius, half length, unit axis): the ray's interval inside
    the infinite cylinder meets the slab between the caps, as for a box."""
    c, r, hl, ax = q[1:4], q[4], q[5], q[7:10]
    oa, da = -(c @ ax), d @ ax
    op = -c - oa * ax
    dp = d - da[:, None] * ax
    A = (dp * dp).sum(1)
    B = dp @ op
    C = op @ op - r * r
    disc = B * B - A * C
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.sqrt(np.maximum(disc, 0.0))
        ts0 = np.where(A > 1e-15, (-B - s) / A, np.where(C <= 0, -np.inf, np.inf))
        ts1 = np.where(A > 1e-15, (-B + s) / A, np.where(C <= 0, np.inf, -np.inf))
        ta, tb = (-hl - oa) / da, (hl - oa) / da
    side_ok = (disc >= 0) | (A <= 1e-15)
    par = np.abs(da) < 1e-15
    tc0 = np.where(par, np.where(abs(oa) <= hl, -np.inf, np.inf), np.minimum(ta, tb))
    tc1 = np.where(par, np.where(abs(oa) <= hl, np.inf, -np.inf), np.maximum(ta, tb))
    tn, tf = np.maximum(ts0, tc0), np.minimum(ts1, tc1)
    ok = side_ok & (tn <= tf)
    t = np.where(ok & (tn > 0), tn, np.inf)
    p = d * np.where(np.isfinite(t), t, 0.0)[:, None]
    radial = p - c - ((p - c) @ ax)[:, None] * ax
    cap = -np.sign(da)[:, None] * ax
    nrm = np.where((ts0 >= tc0)[:, None], radial / r, cap)
    return t, nrm, np.where(ok & (tf > 0), tf, np.inf)


def render(name: str, objects: list[tuple[int, dict]], cam: Camera, width: int, height: int,
           closed_form: dict | None = None) -> Scene:
    """Ray-cast ``objects`` (kind, params in world space) to view-space G-buffers."""
    Rm, eye = cam.world_to_view()
    prims = np.stack([_prim_to_view(k, p, Rm, eye) for k, p in objects])
    f = (height / 2) / math.tan(math.radians(cam.fov_y) / 2)
    yy, xx = np.mgrid[0:height, 0:width]
    d = np.stack([(xx + 0.5 - width / 2) / f, (yy + 0.5 - height / 2) / f, np.ones_like(xx, float)], -1)
    d = d.reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    best = np.full(d.shape[0], np.inf)
    best_back = np.full(d.shape[0], np.inf)
    nrm = np.zeros_like(d)
    pid = np.full(d.shape[0], -1)
    for k, q in enumerate(prims):
        t, nk, tb = _intersect(q, d)
        upd = t < best
        best = np.where(upd, t, best)
        nrm[upd] = nk[upd]
        pid[upd] = k
        best_back = np.minimum(best_back, tb)
    hit = np.isfinite(best)
    pos = d * np.where(hit, best, 0)[:, None]
    pos[~hit] = (0.0, 0.0, np.inf)
    # normals face the camera (planes are seen from either side)
    flip = (nrm * d).sum(1) > 0
    nrm[flip] *= -1
    nrm[~hit] = 0
    back = d * np.where(np.isfinite(best_back), best_back, 0)[:, None]
    back[~np.isfinite(best_back)] = (0.0, 0.0, np.inf)
    with np.errstate(invalid="ignore"):
        world = (pos @ Rm) + eye  # Rm is orthonormal: x = Rm^T v + eye
    world[~hit] = np.nan
    sh = (height, width, 3)
    return Scene(name, pos.reshape(sh).astype(np.float32), nrm.reshape(sh).astype(np.float32),
                 back.reshape(sh).astype(np.float32), pid.reshape(height, width),
                 prims.astype(np.float32), cam.fov_y, world.reshape(sh).astype(np.float32),
                 closed_form or {})


# -- the scenes -------------------------------------------------------------------------
FLOOR = (PLANE, dict(point=(0, 0, 0), normal=(0, 1, 0)))


def sphere_on_plane(width: int = 320, height: int = 240, r: float = 1.0) -> Scene:
    """A sphere of radius ``r`` resting on the floor y = 0 at the origin."""
    cam = Camera((0.0, 3.2 * r, -4.5 * r), (0.0, 0.3 * r, 0.0), 50.0)
    sc = render("sphere", [FLOOR, (SPHERE, dict(center=(0, r, 0), radius=r))], cam, width, height)
    wp, pid = sc.world_position, sc.prim_id

    def cf(ray_len: float) -> np.ndarray:
        # floor points within ray_len of the contact point: every ray that meets the
        # sphere meets it within reach
        x = np.hypot(wp[..., 0], wp[..., 2])
        return np.where((pid == 0) & (x <= ray_len), sphere_on_plane_ao(x, r), np.nan)

    sc.closed_form["sphere_on_plane"] = cf
    return sc


def wall(width: int = 320, height: int = 240) -> Scene:
    """The floor y = 0 meeting a perpendicular wall x = 0 (the scene is x > 0)."""
    cam = Camera((4.0, 2.2, -3.0), (0.6, 0.4, 0.0), 55.0)
    sc = render("wall", [FLOOR, (PLANE, dict(point=(0, 0, 0), normal=(1, 0, 0)))], cam, width, height)
    wp, pid = sc.world_position, sc.prim_id

    def cf(ray_len: float) -> np.ndarray:
        # floor points: distance to the wall is x; wall points: distance to the floor is y
        dist = np.where(pid == 0, wp[..., 0], wp[..., 1])
        return np.where(pid >= 0, wall_ao(dist, ray_len), np.nan)

    sc.closed_form["wall"] = cf
    return sc


def corner(width: int = 320, height: int = 240, alpha: float = 60.0) -> Scene:
    """A dihedral corner of interior angle ``alpha`` degrees: the floor y = 0 (x > 0) and a
    second plane through the z axis, its face at angle ``alpha`` from the floor."""
    a = math.radians(alpha)
    face_dir = (math.cos(a), math.sin(a), 0.0)
    n2 = (math.sin(a), -math.cos(a), 0.0)  # normal pointing into the wedge
    mid = (math.cos(a / 2), math.sin(a / 2), 0.0)
    eye = tuple(5.0 * m for m in mid)
    eye = (eye[0], eye[1], -4.0)
    cam = Camera(eye, (0.6 * mid[0], 0.6 * mid[1], 1.5), 60.0)
    sc = render("corner", [FLOOR, (PLANE, dict(point=(0, 0, 0), normal=n2))], cam, width, height)
    del face_dir
    pid = sc.prim_id

    def cf(ray_len: float) -> np.ndarray:
        if np.isfinite(ray_len):
            return np.full(pid.shape, np.nan)
        return np.where(pid >= 0, corner_ao(alpha), np.nan)

    sc.closed_form["corner"] = cf
    return sc


def box(width: int = 320, height: int = 240) -> Scene:
    """Two boxes on the floor (one turned 30 degrees) before a back wall 1.1 units behind
    the nearer box: the screen-space neighbours of the wall around the boxes are far
    in depth (where SSAO draws halos); calibration sees that case here."""
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    turned = [(c, 0, s), (0, 1, 0), (-s, 0, c)]
    cam = Camera((2.5, 2.0, -5.0), (0.0, 0.5, 0.0), 50.0)
    objs = [FLOOR,
            (BOX, dict(center=(-0.6, 0.6, 0.3), half=(0.6, 0.6, 0.6))),
            (BOX, dict(center=(1.2, 0.35, -0.6), half=(0.5, 0.35, 0.35), axes=turned)),
            (PLANE, dict(point=(0, 0, 2.0), normal=(0, 0, -1)))]
    return render("box", objs, cam, width, height)


def all_scenes(width: int = 320, height: int = 240) -> list[Scene]:
    """The four analytic scenes at one size."""
    return [sphere_on_plane(width, height), wall(width, height), corner(width, height), box(width, height)]


def flat_plane(width: int, height: int, tilt_deg: float, fov_y: float = 60.0) -> Scene:
    """Only the floor, seen from height 2 with the view tilted ``tilt_deg`` below the
    horizon (small = grazing)."""
    t = math.radians(tilt_deg)
    cam = Camera((0.0, 2.0, 0.0), (0.0, 2.0 - math.sin(t), math.cos(t)), fov_y)
    return render(f"plane{tilt_deg:g}", [FLOOR], cam, width, height)


# -- ray-traced AO ----------------------------------------------------------------------
def trace_ao(scene: Scene, ray_len: float, spp: int = 256, seed: int = 0,
             position: np.ndarray | None = None, normal: np.ndarray | None = None,
             device: Device | None = None) -> np.ndarray:
    """Monte-Carlo ray-traced AO of ``scene`` (open fraction: 1 = open, 0 = fully
    occluded), H x W float32.

    ``spp`` is rounded to a square (stratified); ``ray_len`` may be ``inf``. Background 1.
    ``position``/``normal`` default to the scene's buffers (pass others, e.g. a subset).
    """
    dev = device or get_device()
    pos = np.ascontiguousarray(scene.position if position is None else position, np.float32)
    nrm = np.ascontiguousarray(scene.normal if normal is None else normal, np.float32)
    h, w = pos.shape[:2]
    strata = max(1, int(round(math.sqrt(spp))))
    prims = np.ascontiguousarray(scene.prims, np.float32)
    dp = DeviceImage.from_numpy(pos, dev, zero_copy=False)
    dn = DeviceImage.from_numpy(nrm, dev, zero_copy=False)
    dprim = DeviceImage.from_numpy(prims, dev, zero_copy=False)
    out = DeviceImage.empty((h, w), np.float32, dev)
    k = dev.kernel("aotrace.cl", "aotrace")
    rl = np.float32(ray_len if np.isfinite(ray_len) else 3.0e38)
    dev.launch(k, (w, h), (16, 4), dp.buffer, dn.buffer, np.int32(w), np.int32(h), dprim.buffer,
               np.int32(prims.shape[0]), rl, np.int32(strata), np.uint32(seed), out.buffer,
               label="aotrace")
    return out.to_numpy()
