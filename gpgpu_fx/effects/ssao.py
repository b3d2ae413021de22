"""Screen-space ambient occlusion from G-buffers (Mendez, "A Simple and Practical
Approach to SSAO", GameDev.net 2010), with the article's options (sample count,
back-face buffer, distance LOD, bilateral blur) plus half-resolution computation, and
the helpers a depth-only file needs (:func:`position_from_depth`,
:func:`normals_from_position`).

View space follows the article: camera at the origin looking down +z, x right, y down
(row index), depth = +z. AO out: float32 H x W, 1 = open, 0 = fully occluded (the
convention of Cycles', Arnold's and RenderMan's AO passes).
The article's sample pattern is read by one of two estimators: ``"slice"`` (the
default) takes each pattern direction's samples as the horizon of a slice through the
view vector and integrates the visible arc in closed form (GTAO's, Jimenez et al. 2016);
``"article"`` sums the article's per-sample term. The defaults of ``intensity``,
``scale``, ``bias`` and of the refinements (radius multiplier, occluder-distance window,
final contrast) are fitted per sample count and estimator by :mod:`gpgpu_fx.calibrate`
against ray-traced AO with ray length ``radius`` (SLICE_PARAMS, PARAMS). Refinements to
the article, each off by a parameter: sample directions evenly spaced for every count,
the distance window, the contrast curve, depth levels for far samples, the camera
fitted on the device (no host round trip for DeviceImage input), and the estimator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import UsageError
from ..image import DeviceImage, EffectIO, as_numpy
from ..registry import register
from ..runtime import Device

# Calibrated parameter sets of estimator="article" per (samples, back faces), fitted by
# `python -m gpgpu_fx.calibrate --estimator article --samples 4 8 12 16 20 24 28 32` (and
# `--samples 16 --back`) on the analytic scenes (sphere, wall, corner, boxes before a wall) at 192x144 against 256-ray
# AO with ray length = radius; the error quoted (pooled RMSE / correlation) is on the
# held-out rendering (160x120, other ray seed). Counts without an entry take the
# nearest. falloff: where the occluder-distance window starts falling, as a fraction
# of cutoff (in squared distance); contrast: see ssao().
PARAMS: dict[tuple[int, bool], dict[str, float]] = {
    (4, False): dict(intensity=1.7056, scale=0.5638, bias=0.0111, radius_mult=0.8852,
                     cutoff=2.4444, falloff=0.7256, contrast=0.4697),  # 0.0938 / 0.722
    (8, False): dict(intensity=1.7767, scale=0.3934, bias=0.0082, radius_mult=0.9002,
                     cutoff=2.2949, falloff=0.6765, contrast=0.8551),  # 0.0621 / 0.885
    (12, False): dict(intensity=2.4214, scale=0.5282, bias=0.01, radius_mult=0.9157,
                      cutoff=2.3093, falloff=0.6702, contrast=0.4584),  # 0.0547 / 0.911
    (16, False): dict(intensity=2.4234, scale=0.5207, bias=0.01, radius_mult=0.9319,
                      cutoff=2.2917, falloff=0.664, contrast=0.4645),  # 0.0523 / 0.919
    (20, False): dict(intensity=2.4429, scale=0.5212, bias=0.0101, radius_mult=0.9345,
                      cutoff=2.2019, falloff=0.6403, contrast=0.4819),  # 0.0513 / 0.922
    (24, False): dict(intensity=2.4363, scale=0.5293, bias=0.0103, radius_mult=0.942,
                      cutoff=2.2385, falloff=0.5581, contrast=0.5162),  # 0.0513 / 0.923
    (28, False): dict(intensity=2.426, scale=0.5134, bias=0.01, radius_mult=0.9397,
                      cutoff=2.2216, falloff=0.6598, contrast=0.4901),  # 0.0509 / 0.924
    (32, False): dict(intensity=2.4398, scale=0.5254, bias=0.0096, radius_mult=0.9319,
                      cutoff=2.1998, falloff=0.6103, contrast=0.5091),  # 0.0506 / 0.925
    (16, True): dict(intensity=4.5452, scale=0.3241, bias=0.0107, radius_mult=0.9271,
                     cutoff=1.366, falloff=0.5722, contrast=0.6635),  # 0.0562 / 0.905
}
# Its 16-sample record (tests check it on the fitted set and on the held-out one). Before
# (the article's term, fixed 45-degree partners, a hard cutoff, one set for every
# count): sphere 0.033/0.963, wall 0.051/0.957, corner 0.064/0.945, box 0.064/0.895,
# pooled 0.055/0.912; 24 samples were worse than 16.
CALIBRATION = {
    "samples": 16, "size": (192, 144), "spp": 256, "holdout_size": (160, 120),
    "rmse": {"sphere": 0.0311, "wall": 0.0476, "corner": 0.062, "box": 0.062, "all": 0.0523},
    "correlation": {"sphere": 0.9687, "wall": 0.9633, "corner": 0.9519, "box": 0.8995,
                    "all": 0.9189},
    "holdout_rmse": {"sphere": 0.0303, "wall": 0.0478, "corner": 0.0623, "box": 0.0619,
                     "all": 0.0523},
    "holdout_correlation": {"sphere": 0.9694, "wall": 0.9633, "corner": 0.951, "box": 0.9,
                            "all": 0.919},
}


# The same for estimator="slice", the default (GTAO's slice integral over the same
# samples, see ssao()), fitted by `python -m gpgpu_fx.calibrate --samples 4 8 12 16 20 24
# 28 32` (and `--samples 16 --back`). scale and bias stay at 0: refits started off zero
# (0.05, 0.005) end where they start with the held-out error unchanged to 1e-4.
SLICE_PARAMS: dict[tuple[int, bool], dict[str, float]] = {
    (4, False): dict(intensity=0.5639, scale=0.0, bias=0.0, radius_mult=0.9439, cutoff=2.256,
                     falloff=0.2833, contrast=0.7848),  # 0.0942 / 0.721
    (8, False): dict(intensity=0.6989, scale=0.0, bias=0.0, radius_mult=0.9718, cutoff=2.368,
                     falloff=0.2826, contrast=0.7502),  # 0.0539 / 0.913
    (12, False): dict(intensity=0.7707, scale=0.0, bias=0.0, radius_mult=1.0078, cutoff=2.3265,
                      falloff=0.3053, contrast=0.6791),  # 0.0426 / 0.946
    (16, False): dict(intensity=0.7913, scale=0.0, bias=0.0, radius_mult=1.0549, cutoff=2.3552,
                      falloff=0.3124, contrast=0.6487),  # 0.0381 / 0.957
    (20, False): dict(intensity=0.7841, scale=0.0, bias=0.0, radius_mult=0.9782, cutoff=2.2415,
                      falloff=0.3369, contrast=0.7004),  # 0.0359 / 0.962
    (24, False): dict(intensity=0.7973, scale=0.0, bias=0.0, radius_mult=1.0202, cutoff=2.3062,
                      falloff=0.3149, contrast=0.6706),  # 0.0347 / 0.964
    (28, False): dict(intensity=0.8007, scale=0.0, bias=0.0, radius_mult=1.0067, cutoff=2.275,
                      falloff=0.3259, contrast=0.6807),  # 0.0342 / 0.965
    (32, False): dict(intensity=0.8119, scale=0.0, bias=0.0, radius_mult=1.0442, cutoff=2.258,
                      falloff=0.3372, contrast=0.6452),  # 0.0336 / 0.966
    (16, True): dict(intensity=0.8584, scale=0.0, bias=0.0, radius_mult=0.9737, cutoff=1.7986,
                     falloff=0.3589, contrast=0.6897),  # 0.0445 / 0.941
}
# Its 16-sample record, the default's (tests check it on the held-out set). The bar (RMSE
# <= 0.05, correlation >= 0.95 per scene) is met for sphere, wall and corner, not for box,
# where ray marching the screen itself with 256 rays reaches 0.041 / 0.938 at best
# (benchmarks/ssao_ceiling.py: what is hidden behind the boxes and off screen is missing);
# Blender (ssao(P, N, depth=z, radius=1) vs 1 - Cycles AO): correlation 0.934, RMSE 0.061.
SLICE_CALIBRATION = {
    "samples": 16, "size": (192, 144), "spp": 256, "holdout_size": (160, 120),
    "rmse": {"sphere": 0.0217, "wall": 0.0234, "corner": 0.0441, "box": 0.0521, "all": 0.0377},
    "correlation": {"sphere": 0.9791, "wall": 0.9805, "corner": 0.968, "box": 0.8979,
                    "all": 0.9575},
    "holdout_rmse": {"sphere": 0.0214, "wall": 0.0232, "corner": 0.0452, "box": 0.0526,
                     "all": 0.0381},
    "holdout_correlation": {"sphere": 0.9798, "wall": 0.9809, "corner": 0.9664, "box": 0.8959,
                            "all": 0.9566},
}


DEFAULT_ESTIMATOR = "slice"


def calibrated(samples: int, back: bool = False, estimator: str = DEFAULT_ESTIMATOR) -> dict[str, float]:
    """The calibrated defaults (SLICE_PARAMS for ``estimator="slice"``, PARAMS for
    ``"article"``) for a sample count, with or without the back-face buffer (nearest calibrated count when
    that one has none; without a back-face set, the front-only one)."""
    table = SLICE_PARAMS if _slice(estimator) else PARAMS
    keys = [k for k in table if k[1] == back] or [k for k in table if not k[1]]
    best = min(keys, key=lambda k: (abs(k[0] - samples), -k[0]))
    return dict(table[best])


FAR_DEFAULT = 1e9  # depths at/after this (Blender writes 1e10 for sky) are background
RAND_SIZE = 64
MAX_ITER = 8
LOCAL = (16, 4)  # fixed 2D tile: PoCL pays 20-35 ms for every new local size
BLUR_CHUNK, BLUR_LOCAL = 64, (1, 16)  # blur: each work-item a 64-pixel run of a row
DEPTH_SIGMA = 0.05  # blur/upsample depth tolerance, fraction of the pixel's depth


def random_texture(seed: int = 0) -> np.ndarray:
    """The article's 64x64 random-normal texture: unit 2D vectors, seeded (64 x 64 x 2)."""
    rng = np.random.default_rng(np.uint64(seed) + np.uint64(0x55A0))
    ang = rng.uniform(0.0, 2.0 * np.pi, (RAND_SIZE, RAND_SIZE))
    return np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32)


def _spread_order(m: int) -> list[int]:
    """0..m-1 in van der Corput (bit-reversed) order: every prefix is spread evenly."""
    def vdc(k: int) -> float:
        v, d = 0.0, 0.5
        while k:
            v, k, d = v + d * (k & 1), k >> 1, d / 2
        return v
    return sorted(range(m), key=vdc)


def base_directions(iterations: int = 4) -> tuple[np.ndarray, float]:
    """Base vectors of ``iterations`` iterations (iterations x 2) and the angle (radians)
    of their partner set.

    The article's 16 samples: (1,0), (-1,0), (0,1), (0,-1) and the same turned 45
    degrees. For any count the same construction: the base vectors evenly spaced by
    360/iterations degrees and the partners turned by half that, so 4 x iterations
    samples see 2 x iterations evenly spaced directions (the article's LOD line
    ``lerp(6, 2, z/far)`` indexes its 4-entry array past the end, and a fixed 45-degree
    partner leaves 24 samples lopsided). Opposite pairs come first and in bit-reversed
    order, so the iterations LOD keeps (a prefix) stay balanced; a pair's second vector
    is exactly the first negated (the slice kernel shares their slices).
    """
    n = int(iterations)
    if n % 2 == 0:
        ks = [k for m in _spread_order(n // 2) for k in (m, m + n // 2)]
    else:
        ks = _spread_order(n)
    ang = np.array(ks, np.float64) * (2 * np.pi / n)
    d = np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32)
    if n % 2 == 0:  # exact opposites (cos 90 and cos 270 differ in float): the kernel's PAIRED
        d[1::2] = -d[0::2]
    return d, float(np.pi / n)


# -- projection --------------------------------------------------------------------------
def focal_from_view_positions(position: np.ndarray, valid: np.ndarray) -> tuple[float, float, float, float]:
    """Focal lengths and principal point (pixels), ``(fx, fy, cx, cy)``, of a pinhole
    camera from a view-space position buffer.

    For a pinhole camera X/Z is linear in the pixel column and Y/Z in the row:
    ``col + 0.5 = fx * X/Z + cx``; a least-squares line through (X/Z, col) gives fx.
    """
    h, w = valid.shape
    st = max(1, int(math.sqrt(h * w / 20000)))
    yy, xx = np.mgrid[0:h:st, 0:w:st]
    p = position[::st, ::st].astype(np.float64)
    v = valid[::st, ::st]
    if v.sum() < 8:
        raise UsageError("ssao: too few foreground pixels to derive the projection; pass fov_y")
    z = p[..., 2][v]
    out = []
    for axis, coord in ((0, xx), (1, yy)):
        t = p[..., axis][v] / z
        c = coord[v] + 0.5
        var = np.var(t)
        if not var > 1e-18:
            raise UsageError("ssao: the position buffer does not vary across the image; pass fov_y")
        slope = float(np.cov(t, c, bias=True)[0, 1] / var)
        if not slope > 0:
            raise UsageError("ssao: position X/Z (Y/Z) must grow with the column (row): camera "
                             "looking down +z with y down; convert -z renderers at the edge")
        out.append((slope, float(c.mean() - slope * t.mean())))
    return out[0][0], out[1][0], out[0][1], out[1][1]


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


def focal_from_fov(fov_y: float, height: int) -> float:
    """Focal length in pixels for a vertical field of view in degrees."""
    if not 0 < fov_y < 180:
        raise UsageError(f"fov_y must be in (0, 180) degrees, got {fov_y}")
    return (height / 2) / math.tan(math.radians(fov_y) / 2)


def _background(z: np.ndarray, far: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return ~((z > 0) & (z <= far))


@dataclass
class Camera:
    """Pinhole intrinsics (pixels) and the rigid transform from the input's space to view
    space (identity for view-space input): view = rot @ p + trans."""

    fx: float
    fy: float
    cx: float
    cy: float
    rot: np.ndarray
    trans: np.ndarray

    def xf(self) -> np.ndarray:
        return np.concatenate([self.rot.ravel(), self.trans]).astype(np.float32)

    def half(self) -> "Camera":
        # low-res pixel i sits on full-res pixel 2i: x_lo + 0.5 - cx' = (2 x_lo + 0.5 - cx) / 2
        return Camera(self.fx / 2, self.fy / 2, self.cx / 2 + 0.25, self.cy / 2 + 0.25,
                      self.rot, self.trans)


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation with dst ~ rot @ src + trans (Kabsch's SVD method)."""
    cs, cd = src.mean(0), dst.mean(0)
    H = (src - cs).T @ (dst - cd)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    rot = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return rot, cd - rot @ cs


def view_points(z: np.ndarray, xs: np.ndarray, ys: np.ndarray, cam: "Camera") -> np.ndarray:
    """View-space points of pixels (xs, ys) at depth z: z ((x+0.5-cx)/fx, (y+0.5-cy)/fy, 1)."""
    return np.stack([z * (xs + 0.5 - cam.cx) / cam.fx, z * (ys + 0.5 - cam.cy) / cam.fy, z], -1)


def fit_camera(position: np.ndarray, depth: np.ndarray | None, far: float,
               fov_y: float | None) -> Camera:
    """The camera of a G-buffer: intrinsics from ``fov_y`` or from the buffer itself
    (:func:`focal_from_view_positions` / :func:`focal_from_world_positions`), and for
    world-space input (``depth`` given) the rigid world-to-view transform fitted to the
    view points the depth implies (Kabsch's SVD), in double precision on the host.
    :func:`ssao` uses :func:`fit_camera_device` (the same fits on the device); this one is
    its independent check (tests) and a helper for host code."""
    h, w = position.shape[:2]
    z = depth if depth is not None else position[..., 2]
    valid = ~_background(z, far) & np.isfinite(position[..., :3]).all(-1)
    eye = np.eye(3)
    if depth is None:
        if fov_y is not None:
            f = focal_from_fov(float(fov_y), h)
            return Camera(f, f, w / 2, h / 2, eye, np.zeros(3))
        fx, fy, cx, cy = focal_from_view_positions(position, valid)
        return Camera(fx, fy, cx, cy, eye, np.zeros(3))
    f = focal_from_fov(float(fov_y), h) if fov_y is not None else \
        focal_from_world_positions(position, depth, valid)
    cam = Camera(f, f, w / 2, h / 2, eye, np.zeros(3))
    ys, xs = np.nonzero(valid)
    if ys.size < 4:
        raise UsageError("ssao: too few foreground pixels to place the camera")
    sel = np.linspace(0, ys.size - 1, min(ys.size, 20000)).astype(int)
    ys, xs = ys[sel], xs[sel]
    v = view_points(depth[ys, xs].astype(np.float64), xs, ys, cam)
    cam.rot, cam.trans = rigid_fit(position[ys, xs, :3].astype(np.float64), v)
    return cam


CAM_N = 24          # floats in the camera record (layout: clkernels/ssao.cl, ssao_fit_sums)
FIT_ITEMS, FIT_P1, FIT_P2 = 256, 12, 16  # as in ssao.cl
FIT_PIXELS = 20000  # pixels a fit reads (a strided subset), as the host fit


def camera_record(cam: Camera, lod_far: float) -> np.ndarray:
    """The camera record ssao_main reads (CAM_N float32): transform, intrinsics of the
    full and half level, LOD's far, fit status 1."""
    lo = cam.half()
    rec = np.zeros(CAM_N, np.float32)
    rec[:12] = cam.xf()
    rec[12:16] = (cam.fx, cam.fy, cam.cx, cam.cy)
    rec[16:20] = (lo.fx, lo.fy, lo.cx, lo.cy)
    rec[20], rec[21] = lod_far, 1.0
    return rec


def fit_camera_device(dev: Device, pos: DeviceImage, depth: DeviceImage | None, far: float,
                      fov_y: float | None, full_max: bool = False) -> DeviceImage:
    """:func:`fit_camera` on the device, for a G-buffer already there: two small
    reductions and one-work-item solves write the camera record (see
    :func:`camera_record`) into a device buffer; nothing is downloaded, so a pipeline's
    queue never waits for the host. Same fits in float (a strided subset of ~20000
    pixels; the world-space focal length from 16384 hashed pixel pairs; the rotation by
    Horn's quaternion method instead of an SVD), so the camera agrees with the host fit
    to float precision, not bit for bit. A degenerate buffer (too few foreground pixels,
    no variation) gives status 0 and AO 1 (open) everywhere where the host fit raises.
    ``full_max``: LOD's far from every pixel, not the subset."""
    h, w = pos.height, pos.width
    stride = max(1, int(math.sqrt(h * w / FIT_PIXELS)))
    f_given = focal_from_fov(float(fov_y), h) if fov_y is not None else -1.0
    cam = DeviceImage.empty((1, CAM_N), np.float32, dev)
    part = DeviceImage.empty((FIT_ITEMS, FIT_P2), np.float32, dev)
    has_depth = depth is not None
    dbuf = (depth or pos).buffer
    grid = ((FIT_ITEMS,), (64,))
    dev.launch(dev.kernel("ssao.cl", "ssao_fit_sums"), *grid, pos.buffer, np.int32(pos.channels),
               dbuf, np.int32(has_depth), np.int32(has_depth and f_given <= 0), np.int32(w),
               np.int32(h), np.int32(stride), np.int32(full_max), np.float32(far), part.buffer,
               label="ssao_fit")
    dev.launch(dev.kernel("ssao.cl", "ssao_fit_solve"), (1,), (64,), part.buffer,
               np.int32(has_depth), np.float32(f_given), np.int32(w), np.int32(h), cam.buffer,
               label="ssao_fit")
    if has_depth:
        dev.launch(dev.kernel("ssao.cl", "ssao_fit_rigid_sums"), *grid, pos.buffer,
                   np.int32(pos.channels), dbuf, np.int32(w), np.int32(h), np.int32(stride),
                   np.float32(far), cam.buffer, part.buffer, label="ssao_fit")
        dev.launch(dev.kernel("ssao.cl", "ssao_fit_rigid_solve"), (1,), (64,), part.buffer,
                   cam.buffer, label="ssao_fit")
    return cam


_FIT_ERRORS = {
    0: "too few foreground pixels to derive the projection; pass fov_y",
    -1: "the position buffer does not vary across the image; pass fov_y",
    -2: "position X/Z (Y/Z) must grow with the column (row): camera looking down +z with y "
        "down; convert -z renderers at the edge",
    -3: "cannot derive the focal length from position and depth; pass fov_y",
}


def check_camera(rec: np.ndarray, world: bool = False) -> None:
    """Raise :class:`UsageError` for a camera record whose fit failed (status != 1)."""
    st = int(rec[21])
    if st != 1:
        msg = _FIT_ERRORS.get(st, "camera fit failed")
        if world and st == 0:
            msg = "too few foreground pixels to place the camera"
        raise UsageError(f"ssao: {msg}")


def camera_from_record(rec: np.ndarray, level: int = 0) -> Camera:
    """The :class:`Camera` of a camera record (``level`` 1: the half-resolution one)."""
    r = np.asarray(rec, np.float64)
    k = 12 + 4 * level
    return Camera(r[k], r[k + 1], r[k + 2], r[k + 3], r[:9].reshape(3, 3), r[9:12])


@dataclass
class _Prepared:
    """Depth of one resolution level (0 = background), the pixels' own and the back
    faces', each as a chain of decimated levels in one buffer (level 0 first, so the
    first w x h floats are the full depth), and the chain's table for ssao_main."""

    w: int
    h: int
    z: DeviceImage
    back: DeviceImage | None
    levels: list[tuple[int, int, int]]  # (offset, width, height) per level

    @property
    def nlev(self) -> int:
        return len(self.levels) - 1


MIP_Q = 5        # depth level L serves sample offsets of 2^(MIP_Q + L) pixels and more
MAX_LEVELS = 6   # levels past 0 the kernel can pick (ssao.cl LV_PICK)


def depth_levels(w: int, h: int, max_offset_px: float) -> list[tuple[int, int, int]]:
    """(offset, width, height) of the decimated depth levels ssao_main reads for sample
    offsets up to ``max_offset_px`` pixels: level L (2^L-pixel grid) serves offsets of
    at least 2^(MIP_Q + L) pixels, so small screen radii read level 0 only."""
    n = sum(max_offset_px >= 2 ** (MIP_Q + k) for k in range(1, MAX_LEVELS + 1))
    out, off = [], 0
    for lv in range(n + 1):
        lw, lh = -(-w // 2 ** lv), -(-h // 2 ** lv)
        out.append((off, lw, lh))
        off += lw * lh
    return out


def mip_reach(max_px: float, radius_power: float, back: bool) -> float:
    """The largest sample offset (pixels) of a screen radius clamped at ``max_px``: the
    outermost radius of the pattern (ssao_main picks a pixel's level from it)."""
    return float(max_px) * float(sample_radii(radius_power)[7 if back else 3])


def _prep(dev: Device, pos: DeviceImage, depth: DeviceImage | None, back: DeviceImage | None,
          step: int, far: float, xf, max_offset_px: float = 0.0) -> _Prepared:
    sh, sw = pos.height, pos.width
    w, h = -(-sw // step), -(-sh // step)
    levels = depth_levels(w, h, max_offset_px)
    total = levels[-1][0] + levels[-1][1] * levels[-1][2]
    k = dev.kernel("ssao.cl", "ssao_prep")

    def one(src: DeviceImage, dep: DeviceImage | None, label: str) -> DeviceImage:
        z = DeviceImage.empty((1, total), np.float32, dev)
        dev.launch(k, (w, h), LOCAL, src.buffer, (dep or src).buffer, np.int32(dep is not None),
                   np.int32(src.channels), np.int32(sw), np.int32(sh), np.int32(w), np.int32(h),
                   np.int32(step), np.float32(far), xf, z.buffer, label=label)
        for lv, (off, lw, lh) in enumerate(levels[1:], 1):  # every 2^L-th pixel of level 0
            _launch_decimate(dev, z.buffer, 0, 1, w, lw, lh, 2 ** lv, z.buffer, off, label)
        return z

    # the back faces have no depth channel: their own transformed z
    return _Prepared(w, h, one(pos, depth, "ssao_prep"),
                     one(back, None, "ssao_prep_back") if back is not None else None, levels)


def _launch_decimate(dev: Device, src, src_off: int, ch: int, sw: int, w: int, h: int, k: int,
                     dst, dst_off: int, label: str) -> None:
    """ssao_decimate: every k-th pixel of every k-th row of a ch-channel image (rows sw
    wide, from element src_off of buffer src) into w x h pixels at element dst_off of dst."""
    dev.launch(dev.kernel("ssao.cl", "ssao_decimate"), (w, h), LOCAL, src, np.int32(src_off),
               np.int32(ch), np.int32(sw), np.int32(w), np.int32(h), np.int32(k), dst,
               np.int32(dst_off), label=label)


def _levels_buffer(dev: Device, levels: list[tuple[int, int, int]]):
    """ssao_main's level table: the levels' offsets, 8 int32 (their sizes follow from
    level 0's, see depth_levels)."""
    t = np.zeros((1, 8), np.int32)
    t[0, :len(levels)] = [off for off, _, _ in levels]
    return _table(dev, ("levels", *levels), lambda: t, np.int32)


def _check_float(img: DeviceImage, name: str, min_ch: int) -> None:
    if img.dtype != np.float32:
        raise UsageError(f"ssao: {name} must be float32, got {img.dtype}")
    if img.channels < min_ch:
        raise UsageError(f"ssao: {name} needs at least {min_ch} channels, got {img.channels}")


def _float32(img):
    """A DeviceImage as it is, anything else as a C-contiguous float32 array."""
    return img if isinstance(img, DeviceImage) else np.ascontiguousarray(np.asarray(img, np.float32))


def _float_input(io: EffectIO, img, name: str) -> DeviceImage:
    return io.input(_float32(img), name)


# Relative cost per full-res pixel, in units of one full-res sample, of the settings auto
# picks from; from kernel times at 1920x1080 on PoCL, 2 cores (gpgpu_fx.bench.ssao):
# packing ~1, each sample 1, a half-res pass a quarter plus ~0.3 packing and ~2 for
# the depth-aware upsampling, the blur ~0.35 per tap of its two passes.
_AUTO_SETTINGS = [
    dict(samples=s, half_res=hr, blur=b)
    for s in (4, 8, 12, 16, 24, 32)
    for hr in (True, False)
    for b in (0, 2)
]


def _setting_cost(s: dict) -> float:
    c = 1.0 + (s["samples"] / 4 + 0.3 + 2.0 if s["half_res"] else s["samples"])
    return c + (0.35 * (2 * s["blur"] + 1) if s["blur"] else 0.0)


@register("ssao", inputs=("position", "normal"), optional_inputs=("depth", "back_position"))
def ssao(
    position,
    normal,
    samples: int = 16,
    radius: float = 1.0,
    intensity: float | None = None,
    scale: float | None = None,
    bias: float | None = None,
    depth=None,
    fov_y: float | None = None,
    back_position=None,
    lod: bool = False,
    far: float | None = None,
    blur: int = 0,
    seed: int = 0,
    half_res: bool = False,
    quality: Literal["auto"] | None = None,
    error_budget: float = 0.03,
    max_radius_px: float | None = None,
    cutoff: float | None = None,
    falloff: float | None = None,
    radius_mult: float | None = None,
    pattern: Literal["screen", "tangent"] | None = None,
    contrast: float | None = None,
    radius_power: float | None = None,
    estimator: Literal["article", "slice"] | None = None,
    mips: bool = True,
    device: Device | None = None,
):
    """Ambient occlusion of a G-buffer: the article's SSAO samples, read as GTAO slices.

    Parameters
    ----------
    position, normal
        H x W x 3 (or more channels) float32 view-space positions and normals (camera at
        the origin looking down +z, y down), numpy or :class:`DeviceImage`. With
        ``depth`` given they may be world-space instead: the occlusion term only uses
        distances and angles, which a rigid camera transform keeps (the transform to
        view space is fitted from P and depth). The kernel gathers depth only and
        rebuilds positions with the pinhole model. The camera (projection, and the
        world-to-view transform) is fitted on the device for every input
        (:func:`fit_camera_device`), so a DeviceImage call moves no pixels to the host
        and never waits for the queue (numpy input reads back the 96-byte record to
        report a failed fit).
    samples
        Samples per pixel, a multiple of 4 from 4 to 32 (the article's 16 = 4 base
        vectors x 4 radii).
    radius
        Occlusion radius in world units: the ray length of the ray-traced AO it is
        calibrated to approximate. Turned into pixels per pixel (``radius / z``) from
        the projection: derived from a view-space buffer itself (X/Z is linear in the
        column, Y/Z in the row), from ``fov_y`` when given, or, for world-space input,
        from pairs of world positions and their depth.
    intensity, scale, bias
        The article's parameters; None takes the calibrated defaults for the sample
        count and estimator (:func:`calibrated`). ``scale`` is per ``radius``:
        d = |q - p| / radius * scale; a sample's weight is ``1 / (1 + d)``. ``bias``:
        a sample whose direction v has ``dot(n, v) <= bias`` does not occlude (the
        article's ``max(0, dot(n, v) - bias)``). The slice estimator's calibration
        settles on scale = bias = 0 (bias up to 0.1 changes its error by under 1e-4;
        scale 0.2 raises the pooled RMSE from 0.038 to 0.047); both still act when
        given.
    depth
        Optional H x W planar view depth (world units) for world-space P/N.
    fov_y
        Vertical field of view in degrees (square pixels, centred principal point).
    back_position
        Optional back-face position buffer (same space as ``position``): adds the
        article's four extra samples per iteration at 0.375/0.625/0.875/1.125 radius.
    lod
        Distance LOD: ``lerp(1.5, 0.5, z / far)`` times the iterations (the article's
        ``lerp(6, 2, z/far)`` at 16 samples), per pixel.
    far
        Far limit; depth beyond it is background. Default 1e9 (renderers write 1e10 or
        inf for sky); with ``lod`` and no ``far``, LOD uses the largest foreground depth.
    blur
        Radius in pixels of the depth-aware separable bilateral blur; 0 = none.
    seed
        Seed of the random-normal texture; the same seed gives bit-identical output.
    half_res
        Compute at half resolution and upsample depth-aware.
    quality
        ``"auto"``: pick the cheapest (samples, half_res, blur) whose error against a
        32-sample run on a decimated copy (about 480x270) is within ``error_budget``
        (RMSE over foreground pixels); overrides ``samples``, ``half_res`` and ``blur``
        (:func:`auto_quality`). The copy is made on the device for DeviceImage input;
        each probe reads back its small result.
    error_budget
        RMSE budget of ``quality="auto"``.
    max_radius_px
        Clamp of the screen radius (pixels) as z -> 0; default a quarter of the larger
        image side.
    cutoff
        Occluders farther than ``cutoff * radius`` from the pixel are ignored (the
        ray-traced AO this approximates caps its rays at ``radius``); an addition to the
        article, whose only distance term is 1/(1 + d). None: calibrated;
        0 or inf: off (the article exactly).
    falloff
        The occluder weight falls from 1 at ``falloff * cutoff * radius`` to 0 at
        ``cutoff * radius``, linearly in the squared distance (1: a hard cutoff).
        None: calibrated.
    radius_mult
        Sampling radius as a multiple of ``radius`` (the calibration fits it per sample
        count). None: calibrated.
    pattern
        ``"screen"``: the article's disk of ``radius / z`` on the screen; ``"tangent"``:
        a disk of ``radius`` on the pixel's tangent plane, projected (the same world
        neighbourhood at every view angle; the screen disk is foreshortened on surfaces
        seen at an angle). None: the calibrated choice, ``"screen"`` (the tangent disk,
        refitted, measured worse with the article's occlusion term: pooled RMSE 0.068 /
        correlation 0.86 against 0.052 / 0.92 at 16 samples).
    contrast
        Final tone curve ``v + contrast * v * (1 - v)`` of the occlusion v (-1..1; 0 =
        the article's linear output), the role of the final power in HBAO+ and XeGTAO.
        None: calibrated.
    radius_power
        The pattern's radii (0.25, 0.5, 0.75, 1 of the radius; back faces 0.375 ..
        1.125) raised to this power; 1 = the article's. None: calibrated.
    estimator
        ``"slice"`` (None, the default): each pattern direction's samples are one side
        of a slice through the view vector; the side's horizon (the highest sample,
        lowered by the distance window and ``1 / (1 + d)``) bounds the cosine-weighted
        visible arc, integrated in closed form (Jimenez et al.'s GTAO, SIGGRAPH 2016);
        occlusion is 1 - the arcs over the open arcs. ``"article"``: the article's mean
        of ``max(0, n.v - bias) / (1 + d)`` over the samples. Each has its calibrated
        set (SLICE_PARAMS, PARAMS). Held-out error at 16 samples: pooled RMSE 0.038 /
        correlation 0.957 against the article's 0.052 / 0.919; Blender correlation with
        Cycles AO 0.934 against 0.894 (SLICE_CALIBRATION, CALIBRATION). The article's
        sum takes 0.70-0.76x the slice estimator's time (1920x1080, 16 samples, PoCL on
        2 cores; ``benchmarks/ssao_speed.py``). Even sample counts are cheaper per sample
        with the slices (opposite directions share a slice): 12 cost 0.93x of 16, 20
        as much as 24.
    mips
        A pixel whose outermost sample offset r is at least 64 pixels reads a decimated
        depth level for all its samples (a 2^L grid when r >= 2^(5+L): Scalable Ambient
        Obscurance's depth levels, decimated rather than filtered), each sample snapped
        to the nearest grid pixel, at most r/64 away; this keeps the gathers of a large
        screen radius in cache (1920x1080, radius ~200 px: ssao_main about 2x faster,
        the same error against ray-traced AO). False: every sample reads the nearest
        full-resolution pixel, as the article. Screen radii under 64 pixels are
        unaffected either way.
    device
        Device for numpy input.

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32 H x W ambient occlusion, 1 = open, 0 = fully occluded (as Cycles', Arnold's
        and RenderMan's AO passes); background pixels 1.
    """
    if quality is not None:
        if quality != "auto":
            raise UsageError(f"ssao: quality must be None or 'auto', got {quality!r}")
        pick = auto_quality(position, normal, radius=radius, intensity=intensity, scale=scale,
                            bias=bias, depth=depth, fov_y=fov_y, back_position=back_position,
                            lod=lod, far=far, seed=seed, error_budget=error_budget,
                            max_radius_px=max_radius_px, cutoff=cutoff, falloff=falloff,
                            radius_mult=radius_mult, pattern=pattern, contrast=contrast,
                            radius_power=radius_power, estimator=estimator, mips=mips,
                            device=device)
        samples, half_res, blur = pick["samples"], pick["half_res"], pick["blur"]
    samples = int(samples)
    if samples < 4 or samples > 4 * MAX_ITER or samples % 4:
        raise UsageError(f"ssao: samples must be a multiple of 4 from 4 to 32, got {samples}")
    if not radius > 0 or not math.isfinite(radius):
        raise UsageError(f"ssao: radius must be a positive number of world units, got {radius}")
    blur = int(blur)
    if blur < 0 or blur > 16:
        raise UsageError(f"ssao: blur radius must be 0..16 pixels, got {blur}")
    prm = resolve_params(samples, back_position is not None, radius, intensity, scale, bias,
                         radius_mult, cutoff, falloff, pattern, contrast, radius_power, estimator)
    intensity, scale, bias, rmult = prm["intensity"], prm["scale"], prm["bias"], prm["radius_mult"]
    range2, (fa, fb), tangent = prm["range2"], prm["window"], prm["tangent"]
    contrast, rpow = prm["contrast"], prm["radius_power"]
    far_bg = FAR_DEFAULT if far is None else float(far)
    if not far_bg > 0:
        raise UsageError(f"ssao: far must be positive, got {far}")

    io = EffectIO(_float32(position), device, "position")
    dev = io.device
    pos = io.image
    nrm = _float_input(io, normal, "normal")
    _check_float(pos, "position", 3)
    _check_float(nrm, "normal", 3)
    if nrm.shape[:2] != pos.shape[:2]:
        raise UsageError(f"ssao: normal is {nrm.shape[:2]}, position {pos.shape[:2]}")
    dimg = None
    if depth is not None:
        dimg = _float_input(io, depth, "depth")
        if dimg.shape[:2] != pos.shape[:2] or dimg.channels != 1:
            raise UsageError(f"ssao: depth must be H x W matching position, got {dimg.shape}")
    bimg = None
    if back_position is not None:
        bimg = _float_input(io, back_position, "back_position")
        _check_float(bimg, "back_position", 3)
        if bimg.shape[:2] != pos.shape[:2]:
            raise UsageError("ssao: back_position must match position in size")
    h, w = pos.height, pos.width

    # the camera is fitted on the device for every input (no pixel download, the queue
    # never waits; numpy and DeviceImage calls give identical output); numpy callers get
    # a degenerate fit as a one-line error (a 96-byte read: their result comes back anyway)
    cam_img = fit_camera_device(dev, pos, dimg, far_bg, fov_y, full_max=lod and far is None)
    if not isinstance(position, DeviceImage):
        check_camera(cam_img.to_numpy()[0], depth is not None)
    xf = cam_img.buffer

    step = 2 if half_res else 1
    max_px = (max(h, w) / 4 if max_radius_px is None else float(max_radius_px)) / step
    reach = mip_reach(max_px, rpow, bimg is not None) if mips else 0.0
    full = _prep(dev, pos, dimg, bimg, 1, far_bg, xf, 0.0 if half_res else reach)
    lvl = _prep(dev, pos, dimg, bimg, 2, far_bg, xf, reach) if half_res else full
    rnd = _random_buffer(dev, seed)
    iters = _iterations(samples // 4, lod)
    dirs = _dirs_buffer(dev, iters, rpow)
    turn = base_directions(iters)[1]
    out = io.output((h, w), np.float32)
    direct = not half_res and not blur
    ao = out if direct else DeviceImage.empty((lvl.h, lvl.w), np.float32, dev)
    k = dev.kernel("ssao.cl", "ssao_main",
                   _main_options(samples // 4, lvl.back is not None, lod, tangent, prm["slice"]))
    back_buf = lvl.back.buffer if lvl.back is not None else lvl.z.buffer
    dev.launch(k, (lvl.w, lvl.h), LOCAL, lvl.z.buffer, nrm.buffer, np.int32(nrm.channels),
               np.int32(w), np.int32(step), xf, back_buf,
               rnd, dirs, np.int32(lvl.w), np.int32(lvl.h),
               np.float32(radius * rmult), np.float32(max_px), np.float32(intensity),
               np.float32(scale), np.float32(bias), np.float32(range2),
               np.float32(math.cos(turn)), np.float32(math.sin(turn)), np.float32(fa), np.float32(fb),
               np.float32(contrast),
               np.float32(far_bg if lod and far is not None else -1.0),
               _levels_buffer(dev, lvl.levels), np.int32(lvl.nlev), ao.buffer,
               label="ssao_main")
    inv_sz = np.float32(1.0 / DEPTH_SIGMA)
    if half_res:
        target = out if not blur else DeviceImage.empty((h, w), np.float32, dev)
        k = dev.kernel("ssao.cl", "ssao_upsample")
        dev.launch(k, (w, h), LOCAL, ao.buffer, lvl.z.buffer, np.int32(lvl.w), np.int32(lvl.h),
                   full.z.buffer, np.int32(w), np.int32(h), inv_sz, target.buffer,
                   label="ssao_upsample")
        ao = target
    if blur:
        tmp = DeviceImage.empty((h, w), np.float32, dev)
        opt = f"-DBLUR_R={blur}"
        kh = dev.kernel("ssao.cl", "ssao_blur_h", opt)
        kv = dev.kernel("ssao.cl", "ssao_blur_v", opt)
        grid = (-(-w // BLUR_CHUNK), h)
        dev.launch(kh, grid, BLUR_LOCAL, ao.buffer, full.z.buffer, np.int32(w), np.int32(h),
                   np.int32(BLUR_CHUNK), inv_sz, tmp.buffer, label="ssao_blur_h")
        dev.launch(kv, grid, BLUR_LOCAL, tmp.buffer, full.z.buffer, np.int32(w), np.int32(h),
                   np.int32(BLUR_CHUNK), inv_sz, out.buffer, label="ssao_blur_v")
    return io.result(out)


def resolve_params(samples: int, back: bool, radius: float, intensity=None, scale=None, bias=None,
                   radius_mult=None, cutoff=None, falloff=None, pattern=None, contrast=None,
                   radius_power=None, estimator=None) -> dict:
    """The occlusion parameters of :func:`ssao` (None: the calibrated value), checked, with
    the cutoff and falloff turned into ``range2`` and ``window`` (fa, fb) in world units,
    ``pattern`` into ``tangent`` and ``estimator`` into ``slice``; shared with the numpy
    reference."""
    est = DEFAULT_ESTIMATOR if estimator is None else estimator
    prm = calibrated(samples, back, est)
    rmult = prm["radius_mult"] if radius_mult is None else float(radius_mult)
    if not rmult > 0 or not math.isfinite(rmult):
        raise UsageError(f"ssao: radius_mult must be positive, got {radius_mult}")
    cut = prm["cutoff"] if cutoff is None else cutoff
    out = dict(
        intensity=prm["intensity"] if intensity is None else float(intensity),
        scale=prm["scale"] if scale is None else float(scale),
        bias=prm["bias"] if bias is None else float(bias),
        radius_mult=rmult,
        range2=_range2(cut, radius),
        window=_window(cut, prm["falloff"] if falloff is None else falloff, radius),
        tangent=_tangent(prm.get("pattern", "screen") if pattern is None else pattern),
        slice=_slice(est),
        contrast=prm.get("contrast", 0.0) if contrast is None else float(contrast),
        radius_power=prm.get("radius_power", 1.0) if radius_power is None else float(radius_power),
    )
    if not 0.25 <= out["radius_power"] <= 4:
        raise UsageError(f"ssao: radius_power must be in [0.25, 4], got {radius_power}")
    if not -1 <= out["contrast"] <= 1:
        raise UsageError(f"ssao: contrast must be in [-1, 1], got {contrast}")
    return out


def _slice(estimator: str) -> bool:
    if estimator not in ("article", "slice"):
        raise UsageError(f"ssao: estimator must be 'article' or 'slice', got {estimator!r}")
    return estimator == "slice"


def _tangent(pattern: str) -> bool:
    if pattern not in ("screen", "tangent"):
        raise UsageError(f"ssao: pattern must be 'screen' or 'tangent', got {pattern!r}")
    return pattern == "tangent"


def _iterations(iterations: int, lod: bool) -> int:
    """Iterations the kernel is built for (LOD: up to 1.5x, masked per pixel)."""
    return min(MAX_ITER, int(1.5 * iterations)) if lod else iterations


def _window(cutoff: float, falloff: float, radius: float) -> tuple[float, float]:
    """(fa, fb) of the occluder-distance window clamp(fa - d^2 fb, 0, 1): 1 up to
    ``falloff * cutoff * radius``, 0 from ``cutoff * radius`` (d in world units),
    linear in d^2 between."""
    c, f = float(cutoff), float(falloff)
    if not 0 <= f <= 1:
        raise UsageError(f"ssao: falloff must be in [0, 1], got {falloff}")
    if c == 0 or not math.isfinite(c) or f >= 1:
        return 1.0, 0.0
    r1 = (c * radius) ** 2
    span = r1 * (1 - f * f)
    return r1 / span, 1.0 / span


def _range2(cutoff: float, radius: float) -> float:
    """Squared occluder distance cutoff in world units (3e38 = off)."""
    c = float(cutoff)
    if c < 0 or math.isnan(c):
        raise UsageError(f"ssao: cutoff must be >= 0 (0 = off), got {cutoff}")
    if c == 0 or not math.isfinite(c):
        return 3.0e38
    return min((c * radius) ** 2, 3.0e38)


def _main_options(iterations: int, back: bool, lod: bool, tangent: bool = False,
                  slice_: bool = False) -> str:
    """Build options of ssao_main: the sample loop is unrolled at build time (see the
    kernel); LOD builds up to 1.5x the iterations and skips per pixel; TANGENT the
    tangent-plane pattern; SLICE the slice estimator (PAIRED: opposite iterations share
    their slices); MIP_Q the depth levels' start."""
    top = _iterations(iterations, lod)
    tail = (f" -DBACK={int(back)} -DMIP_Q={MIP_Q}" + (" -DTANGENT=1" if tangent else "")
            + (" -DSLICE=1" if slice_ else "")
            + (" -DPAIRED=1" if slice_ and top % 2 == 0 else ""))  # see base_directions
    if lod:
        return f"-DITER={top} -DITER_BASE={iterations} -DLODK=1" + tail
    return f"-DITER={iterations}" + tail


_TABLES: dict[tuple, DeviceImage] = {}


def _table(dev: Device, key: tuple, make, dtype=np.float32):
    """A constant table (``make()`` as ``dtype``) on ``dev``, uploaded once per key."""
    key = (id(dev), *key)
    img = _TABLES.get(key)
    if img is None:
        if len(_TABLES) > 64:
            _TABLES.clear()
        img = _TABLES[key] = DeviceImage.from_numpy(np.ascontiguousarray(make(), dtype), dev,
                                                    zero_copy=False)
    return img.buffer


def _random_buffer(dev: Device, seed: int):
    """The random-normal texture of ``seed`` on ``dev``, uploaded once."""
    return _table(dev, ("rnd", int(seed)), lambda: random_texture(seed))


def sample_radii(power: float = 1.0) -> np.ndarray:
    """The pattern's radii as fractions of the radius (8: front, then back faces): the
    article's 0.25, 0.5, 0.75, 1 and 0.375 .. 1.125, raised to ``power`` (> 1 moves
    samples in towards the pixel, where nearby occluders weigh most)."""
    r = np.array([0.25, 0.5, 0.75, 1.0, 0.375, 0.625, 0.875, 1.125], np.float64)
    return (r ** float(power)).astype(np.float32)


def _dirs_buffer(dev: Device, iterations: int, power: float):
    """Constant buffer: the base directions, then the 8 radii."""
    return _table(dev, ("dirs", int(iterations), float(power)),
                  lambda: np.concatenate([base_directions(iterations)[0].ravel(), sample_radii(power)])[None])


AUTO_PIXELS = 1 << 17  # quality="auto" probes a copy of about this many pixels (~480x270)


def _decimate(img, k: int):
    """Every ``k``-th pixel of every ``k``-th row: on the device for a DeviceImage (no
    download), by slicing for numpy; None stays None."""
    if img is None or k == 1:
        return img
    if not isinstance(img, DeviceImage):
        return np.ascontiguousarray(np.asarray(img, np.float32)[::k, ::k])
    _check_float(img, "input", 1)
    h, w = -(-img.height // k), -(-img.width // k)
    out = DeviceImage.empty((h, w) if img.channels == 1 else (h, w, img.channels), np.float32, img.device)
    _launch_decimate(img.device, img.buffer, 0, img.channels, img.width, w, h, k, out.buffer, 0,
                     "ssao_auto")
    return out


def auto_quality(position, normal, *, error_budget: float = 0.03, **kw) -> dict:
    """The cheapest setting of ``_AUTO_SETTINGS`` meeting ``error_budget``.

    The error of each setting is estimated as its RMSE (foreground pixels) against a
    32-sample run, both on a copy of the G-buffer decimated to about ``AUTO_PIXELS``
    pixels (every k-th pixel, k >= 2, so the pixel radius shrinks with it; made on the
    device for DeviceImage input): "model no more than a scene needs". Settings are tried
    cheapest first and the first within budget wins. Returns the setting plus
    ``estimated_rmse`` and the decimation ``k``. ``kw``: the other :func:`ssao`
    parameters (``samples``, ``half_res``, ``blur`` and ``quality`` are ignored).
    """
    h, w = (position.height, position.width) if isinstance(position, DeviceImage) else np.shape(position)[:2]
    k = max(2, math.ceil(math.sqrt(h * w / AUTO_PIXELS)))
    kw = {n: v for n, v in kw.items() if n not in ("samples", "half_res", "blur", "quality")}
    # without fov_y the projection is derived from the small buffer itself, which divides
    # the focal length by k with the image; an explicit pixel clamp shrinks alike
    small = dict(kw, depth=_decimate(kw.get("depth"), k), back_position=_decimate(kw.get("back_position"), k))
    if small.get("max_radius_px") is not None:
        small["max_radius_px"] = small["max_radius_px"] / k
    ps, ns = _decimate(position, k), _decimate(normal, k)
    z = small["depth"] if small["depth"] is not None else ps
    z = as_numpy(z)
    z = z if z.ndim == 2 else z[..., 2]
    fg = ~_background(z, FAR_DEFAULT if kw.get("far") is None else float(kw["far"]))
    if not fg.any():
        return dict(samples=4, half_res=True, blur=0, estimated_rmse=0.0, k=k)
    ref = as_numpy(ssao(ps, ns, samples=32, **small))[fg]
    for s in sorted(_AUTO_SETTINGS, key=_setting_cost):
        est = as_numpy(ssao(ps, ns, samples=s["samples"], half_res=s["half_res"], blur=s["blur"], **small))[fg]
        err = float(np.sqrt(np.mean((est - ref) ** 2)))
        if err <= error_budget:
            return dict(s, estimated_rmse=err, k=k)
    return dict(samples=32, half_res=False, blur=0, estimated_rmse=0.0, k=k)


@register("composite_ao", inputs=("color", "ao"))
def composite_ao(color, ao, device: Device | None = None):
    """The article's composite: colour (ambient) times ``ao``; alpha kept.

    Parameters
    ----------
    color
        H x W x C float image (C >= 3; numpy is converted to float32, 8-bit to 0-1) or a
        float32 DeviceImage.
    ao
        H x W ambient occlusion from :func:`ssao` (1 = open, 0 = occluded), or a
        renderer's AO pass.

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32, same shape as ``color``.
    """
    if not isinstance(color, DeviceImage):
        c = np.asarray(color)
        if c.dtype == np.uint8:
            c = c.astype(np.float32) / 255.0
        elif c.dtype == np.uint16:
            c = c.astype(np.float32) / 65535.0
        color = np.ascontiguousarray(c, dtype=np.float32)
    io = EffectIO(color, device, "color")
    col = io.image
    if col.dtype != np.float32:
        raise UsageError(f"composite_ao: color must be float32 on the device, got {col.dtype}")
    a = _float_input(io, ao, "ao")
    if a.shape[:2] != col.shape[:2] or a.channels != 1:
        raise UsageError(f"composite_ao: ao must be H x W matching color, got {a.shape}")
    dev = io.device
    out = io.output(col.shape, np.float32)
    n = col.height * col.width
    k = dev.kernel("ssao.cl", "composite_ao")
    dev.launch(k, (n,), (64,), col.buffer, a.buffer, np.int32(n), np.int32(col.channels),
               out.buffer, label="composite_ao")
    return io.result(out)


@register("position_from_depth", inputs=("depth",), outputs=("position",))
def position_from_depth(
    depth,
    fov_y: float = 45.0,
    radial: bool = False,
    convention: Literal["+z", "-z"] = "+z",
    device: Device | None = None,
):
    """View-space positions from a depth channel (pinhole camera, square pixels,
    principal point at the image centre).

    Parameters
    ----------
    depth
        H x W float depth (numpy or DeviceImage).
    fov_y
        Vertical field of view in degrees.
    radial
        False: depth is planar (the z coordinate, e.g. EXR ``Z`` from most renderers);
        True: depth is the distance from the camera along the pixel's ray.
    convention
        ``"+z"``: depth grows away from the camera (this package's view space). ``"-z"``:
        the values are view-space z of a renderer looking down -z (OpenGL), negative in
        front of the camera; they are negated.

    Returns
    -------
    numpy.ndarray or DeviceImage
        H x W x 3 float32 view-space positions (camera looking down +z, y down);
        background depth keeps its z (0, inf, NaN) so :func:`ssao` treats it as sky.
    """
    if convention not in ("+z", "-z"):
        raise UsageError(f"position_from_depth: convention must be '+z' or '-z', got {convention!r}")
    if not isinstance(depth, DeviceImage):
        depth = np.ascontiguousarray(np.asarray(depth, np.float32))
        if depth.ndim == 3 and depth.shape[2] == 1:
            depth = depth[..., 0]
    io = EffectIO(depth, device, "depth")
    d = io.image
    if d.channels != 1 or d.dtype != np.float32:
        raise UsageError(f"position_from_depth: depth must be H x W float32, got {d.shape} {d.dtype}")
    h, w = d.height, d.width
    f = focal_from_fov(float(fov_y), h)
    dev = io.device
    out = io.output((h, w, 3), np.float32)
    k = dev.kernel("ssao.cl", "position_from_depth")
    dev.launch(k, (w, h), LOCAL, d.buffer, np.int32(w), np.int32(h), np.float32(f), np.float32(f),
               np.float32(w / 2), np.float32(h / 2), np.int32(bool(radial)),
               np.float32(-1.0 if convention == "-z" else 1.0), out.buffer, label="position_from_depth")
    return io.result(out)


@register("normals_from_position", inputs=("position",), outputs=("normal",))
def normals_from_position(position, device: Device | None = None):
    """Unit normals from view-space positions (one-sided differences on the side with the
    smaller depth change, so depth edges keep their normals; facing the camera).

    Parameters
    ----------
    position
        H x W x 3 float32 view-space positions.

    Returns
    -------
    numpy.ndarray or DeviceImage
        H x W x 3 float32 normals; (0, 0, 0) on background.
    """
    io = EffectIO(_float32(position), device, "position")
    p = io.image
    _check_float(p, "position", 3)
    h, w = p.height, p.width
    dev = io.device
    out = io.output((h, w, 3), np.float32)
    k = dev.kernel("ssao.cl", "normals_from_position")
    dev.launch(k, (w, h), LOCAL, p.buffer, np.int32(p.channels), np.int32(w), np.int32(h),
               out.buffer, label="normals_from_position")
    return io.result(out)
