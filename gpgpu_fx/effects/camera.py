"""The camera of an SSAO G-buffer: pinhole intrinsics and the transform from the buffer's
space to the canonical view space (camera at the origin looking down +z, x right, y down,
as OpenCV's camera), fitted from the buffer itself.

Buffers in other conventions are accepted: AO depends only on distances and angles, which
axis flips and rigid motions keep, so the signs are fitted with the projection here, at
the edge, and the kernels always see the canonical space.

* View-space positions: the majority sign of z says whether the camera looks down +z
  (this package, D3D, Unity) or -z (OpenGL, Blender); for a pinhole camera X/Z is linear
  in the pixel column and Y/Z in the row, and the sign of each slope says whether x grows
  to the right and y downwards (y up: D3D, Unity, OpenGL, Blender). The transform is the
  diagonal of those signs.
* World-space positions with a planar view depth: the focal length from pixel pairs, then
  the rigid transform (or, for a left-handed world, the rigid transform after a
  reflection) between the world positions and the view points the depth implies.

:func:`fit_camera` does this on the host in double precision (tests and host code);
:func:`fit_camera_device` does the same fits on the device for :func:`gpgpu_fx.ssao`, so
a G-buffer already there moves no pixel to the host. The result is a camera record of
``CAM_N`` floats whose layout ``clkernels/ssao_camera.h`` defines.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._ssao_shared import FAR_DEFAULT
from ..errors import UsageError
from ..image import DeviceImage
from ..runtime import Device, kernel_dir

FIT_ITEMS = 256     # work-items of the device fit's reductions
FIT_P1 = 22         # floats each writes in the first reduction (layout: ssao_camera.cl)
FIT_P2 = 16         # ... and in the rigid fit's
FIT_PAIRS = 64      # pixel pairs each draws for the world-space focal length
FIT_PIXELS = 20000  # pixels a fit reads (a strided subset)


@lru_cache(maxsize=None)
def header_constants(name: str) -> dict[str, int]:
    """The ``#define NAME <integer>`` constants of a header in ``clkernels`` (record
    layouts are written once, there)."""
    text = (kernel_dir() / name).read_text()
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define\s+([A-Z_][A-Z0-9_]*)\s+(-?\d+)\s*$",
                                                  text, re.M)}


def cam_offsets() -> dict[str, int]:
    """The camera record's offsets (``CAM_ROT``, ``CAM_FULL``, ..., ``CAM_N``)."""
    return header_constants("ssao_camera.h")


def fit_options() -> str:
    """Build options of ``ssao_camera.cl``: the fit's sizes, defined here once."""
    return f"-DFIT_ITEMS={FIT_ITEMS} -DFIT_P1={FIT_P1} -DFIT_P2={FIT_P2} -DFIT_PAIRS={FIT_PAIRS}"


def background(z: np.ndarray, far: float) -> np.ndarray:
    """Background pixels of a depth: 0, negative, inf, NaN or beyond ``far``."""
    with np.errstate(invalid="ignore"):
        return ~((z > 0) & (z <= far))


@dataclass
class Camera:
    """Pinhole intrinsics (pixels) and the transform from the input's space to view space
    (identity for canonical view-space input; a reflection for flipped axes):
    view = rot @ p + trans."""

    fx: float
    fy: float
    cx: float
    cy: float
    rot: np.ndarray
    trans: np.ndarray



def focal_from_fov(fov_y: float, height: int) -> float:
    """Focal length in pixels for a vertical field of view in degrees."""
    if not 0 < fov_y < 180:
        raise UsageError(f"fov_y must be in (0, 180) degrees, got {fov_y}")
    return (height / 2) / math.tan(math.radians(fov_y) / 2)


def view_axes(position: np.ndarray, far: float) -> tuple[np.ndarray, np.ndarray]:
    """The axis signs ``(sx, sy, sz)`` of a view-space position buffer and the pixels
    that are foreground in it (``|z|`` in (0, far], finite, z of the majority sign).
    ``sz`` is -1 for a camera looking down -z; ``sx``, ``sy`` come with
    :func:`focal_from_view_positions`."""
    p = np.asarray(position[..., :3], np.float64)
    with np.errstate(invalid="ignore"):
        fin = np.isfinite(p).all(-1) & ~background(np.abs(p[..., 2]), far)
        neg = fin & (p[..., 2] < 0)
    sz = -1.0 if neg.sum() > (fin & ~neg).sum() else 1.0
    return np.array([1.0, 1.0, sz]), fin & ((p[..., 2] < 0) == (sz < 0))


def focal_from_view_positions(position: np.ndarray, valid: np.ndarray,
                              sz: float = 1.0) -> tuple[float, float, float, float, float, float]:
    """Focal lengths, principal point (pixels) and the x, y axis signs,
    ``(fx, fy, cx, cy, sx, sy)``, of a pinhole camera from a view-space position buffer.

    ``col + 0.5 = sx fx X / |Z| + cx``: a least-squares line through (X/|Z|, col) gives
    ``sx fx`` (likewise for the row and Y); ``sz``: the sign of z in front of the camera.
    """
    h, w = valid.shape
    st = max(1, int(math.sqrt(h * w / FIT_PIXELS)))
    yy, xx = np.mgrid[0:h:st, 0:w:st]
    p = position[::st, ::st].astype(np.float64)
    v = valid[::st, ::st]
    if v.sum() < 8:
        raise UsageError("ssao: too few foreground pixels to derive the projection; pass fov_y")
    z = sz * p[..., 2][v]
    out = []
    for axis, coord in ((0, xx), (1, yy)):
        t = p[..., axis][v] / z
        c = coord[v] + 0.5
        var = np.var(t)
        if not var > 1e-18:
            raise UsageError("ssao: the position buffer does not vary across the image; pass fov_y")
        slope = float(np.cov(t, c, bias=True)[0, 1] / var)
        if slope == 0:
            raise UsageError("ssao: the position buffer does not vary across the image; pass fov_y")
        out.append((abs(slope), float(c.mean() - slope * t.mean()), math.copysign(1.0, slope)))
    return out[0][0], out[1][0], out[0][1], out[1][1], out[0][2], out[1][2]


def focal_from_world_positions(position: np.ndarray, depth: np.ndarray, valid: np.ndarray,
                               seed: int = 0) -> float:
    """Focal length (pixels) from world-space positions and planar view depth.

    A rigid camera transform keeps distances, and view-space points are
    ``z * ((u - cx) / f, (v - cy) / f, 1)`` with the principal point at the image
    centre, so for pixel pairs ``|dP|^2 - dz^2 = |d(z u'), d(z v')|^2 / f^2``; a
    least-squares fit over random pairs gives ``1 / f^2`` (works for flat scenes too).
    """
    h, w = valid.shape
    ys, xs = np.nonzero(valid)
    if ys.size < 16:
        raise UsageError("ssao: too few foreground pixels to derive the projection; pass fov_y")
    rng = np.random.default_rng(seed)
    a = rng.integers(0, ys.size, 8000)
    b = rng.integers(0, ys.size, 8000)
    P = position[ys, xs, :3].astype(np.float64)
    z = depth[ys, xs].astype(np.float64)
    su = z * (xs + 0.5 - w / 2)
    sv = z * (ys + 0.5 - h / 2)
    num = ((P[a] - P[b]) ** 2).sum(1) - (z[a] - z[b]) ** 2
    den = (su[a] - su[b]) ** 2 + (sv[a] - sv[b]) ** 2
    inv_f2 = float((num * den).sum() / max((den * den).sum(), 1e-300))
    if not inv_f2 > 0:
        raise UsageError("ssao: cannot derive the focal length from position and depth; pass fov_y")
    return 1.0 / math.sqrt(inv_f2)


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The orthogonal map and translation with ``dst ~ rot @ src + trans``: Kabsch's SVD
    rotation, or the rotation after a reflection of z (a left-handed source) where that
    fits clearly better (a planar point set fits both alike: the rotation is kept)."""
    cs, cd = src.mean(0), dst.mean(0)
    best = None
    for refl in (1.0, -1.0):
        D = np.diag([1.0, 1.0, refl])
        H = ((src - cs) @ D).T @ (dst - cd)
        U, _, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
        rot = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T @ D
        res = float((((src - cs) @ rot.T - (dst - cd)) ** 2).sum())
        if best is None or res < best[0] * (1 - 1e-6) - 1e-12:
            best = (res, rot)
    rot = best[1]
    return rot, cd - rot @ cs


def view_points(z: np.ndarray, xs: np.ndarray, ys: np.ndarray, cam: Camera) -> np.ndarray:
    """View-space points of pixels (xs, ys) at depth z: z ((x+0.5-cx)/fx, (y+0.5-cy)/fy, 1)."""
    return np.stack([z * (xs + 0.5 - cam.cx) / cam.fx, z * (ys + 0.5 - cam.cy) / cam.fy, z], -1)


def fit_camera(position: np.ndarray, depth: np.ndarray | None, far: float = FAR_DEFAULT,
               fov_y: float | None = None) -> Camera:
    """The camera of a G-buffer on the host, in double precision: the axis signs and
    intrinsics of a view-space buffer, or for world-space input (``depth`` given) the
    focal length and the rigid (or reflected) world-to-view transform fitted to the view
    points the depth implies. :func:`fit_camera_device` is the same on the device."""
    h, w = position.shape[:2]
    if depth is None:
        signs, valid = view_axes(position, far)
        fx, fy, cx, cy, sx, sy = focal_from_view_positions(position, valid, signs[2])
        if fov_y is not None:
            fx = fy = focal_from_fov(float(fov_y), h)
            cx, cy = w / 2, h / 2
        return Camera(fx, fy, cx, cy, np.diag([sx, sy, signs[2]]), np.zeros(3))
    valid = ~background(depth, far) & np.isfinite(position[..., :3]).all(-1)
    f = focal_from_fov(float(fov_y), h) if fov_y is not None else \
        focal_from_world_positions(position, depth, valid)
    cam = Camera(f, f, w / 2, h / 2, np.eye(3), np.zeros(3))
    ys, xs = np.nonzero(valid)
    if ys.size < 4:
        raise UsageError("ssao: too few foreground pixels to place the camera")
    sel = np.linspace(0, ys.size - 1, min(ys.size, FIT_PIXELS)).astype(int)
    ys, xs = ys[sel], xs[sel]
    v = view_points(depth[ys, xs].astype(np.float64), xs, ys, cam)
    cam.rot, cam.trans = rigid_fit(position[ys, xs, :3].astype(np.float64), v)
    return cam


def fit_camera_device(dev: Device, pos: DeviceImage, depth: DeviceImage | None, far: float,
                      fov_y: float | None) -> DeviceImage:
    """:func:`fit_camera` on the device, for a G-buffer already there: two small
    reductions and one-work-item solves write the camera record into a device buffer;
    nothing is downloaded, so a pipeline's queue never waits for the host. The same fits
    in float (a strided subset of about ``FIT_PIXELS`` pixels; the world-space focal
    length from hashed pixel pairs; the rotation by Horn's quaternion method instead of an
    SVD), so the camera agrees with the host fit to float precision, not bit for bit. A
    degenerate buffer gives a status other than 1 (the kernels then write AO 1) where the
    host fit raises."""
    h, w = pos.height, pos.width
    stride = max(1, int(math.sqrt(h * w / FIT_PIXELS)))
    f_given = focal_from_fov(float(fov_y), h) if fov_y is not None else -1.0
    cam = DeviceImage.empty((1, cam_offsets()["CAM_N"]), np.float32, dev)
    part = DeviceImage.empty((FIT_ITEMS, max(FIT_P1, FIT_P2)), np.float32, dev)
    has_depth = depth is not None
    dbuf = (depth or pos).buffer
    grid = ((FIT_ITEMS,), (64,))
    opt = fit_options()
    dev.launch(dev.kernel("ssao_camera.cl", "ssao_fit_sums", opt), *grid, pos.buffer,
               np.int32(pos.channels), dbuf, np.int32(has_depth), np.int32(has_depth and f_given <= 0),
               np.int32(w), np.int32(h), np.int32(stride), np.float32(far),
               part.buffer, label="ssao_fit")
    dev.launch(dev.kernel("ssao_camera.cl", "ssao_fit_solve", opt), (1,), (64,), part.buffer,
               np.int32(has_depth), np.float32(f_given), np.int32(w), np.int32(h), cam.buffer,
               label="ssao_fit")
    if has_depth:
        dev.launch(dev.kernel("ssao_camera.cl", "ssao_fit_rigid_sums", opt), *grid, pos.buffer,
                   np.int32(pos.channels), dbuf, np.int32(w), np.int32(h), np.int32(stride),
                   np.float32(far), cam.buffer, part.buffer, label="ssao_fit")
        dev.launch(dev.kernel("ssao_camera.cl", "ssao_fit_rigid_solve", opt), (1,), (64,),
                   part.buffer, cam.buffer, label="ssao_fit")
    return cam


_FIT_ERRORS = {
    0: "too few foreground pixels to derive the projection; pass fov_y",
    -1: "the position buffer does not vary across the image; pass fov_y",
    -3: "cannot derive the focal length from position and depth; pass fov_y",
}


def check_camera(rec: np.ndarray, world: bool = False) -> None:
    """Raise :class:`UsageError` for a camera record whose fit failed (status != 1)."""
    st = int(rec[cam_offsets()["CAM_STATUS"]])
    if st != 1:
        msg = _FIT_ERRORS.get(st, "camera fit failed")
        if world and st == 0:
            msg = "too few foreground pixels to place the camera"
        raise UsageError(f"ssao: {msg}")
