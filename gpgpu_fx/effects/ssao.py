"""Screen-space ambient occlusion from G-buffers.

The sampling follows horizon-based AO (GTAO: Jimenez et al., "Practical Real-Time
Strategies for Accurate Indirect Occlusion", SIGGRAPH 2016): per pixel one slice through
the view vector in a noise-drawn screen direction, marched on both sides out to the ray
length. Each sample is an occluder of finite thickness, a slab behind the visible
surface, and the slabs are united in a visibility bitmask of equal-weight sectors
(Therrien et al., "Screen Space Indirect Lighting with Visibility Bitmask", 2023); the
thickness comes from the occluder's curvature, or exactly from a back-face buffer. The
article the project started from (Mendez, "A Simple and Practical Approach to SSAO",
GameDev.net 2010) lends the G-buffer interface, the depth-aware blur and the advanced
``intensity`` / ``scale`` / ``bias`` parameters. Kernels: ``clkernels/ssao.cl``; the
camera fit: :mod:`gpgpu_fx.effects.camera`; the G-buffer helpers:
:mod:`gpgpu_fx.effects.gbuffer`.

AO out: float32 H x W, 1 = open, 0 = fully occluded (the convention of Cycles', Arnold's
and RenderMan's AO passes).

Fitted internals (thickness model, step spacing, radius multiplier, the default
intensity and tone curve) live in one :class:`Tuning` per sample count, read from
``ssao_tuning.json``, which ``python -m gpgpu_fx.calibrate`` writes.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Literal

import numpy as np

from ..errors import UsageError
from ..image import DeviceImage, EffectIO, as_numpy
from ..registry import register
from ..runtime import Device
from .._ssao_shared import (DEPTH_SIGMA, FAR_DEFAULT, LANES, MAX_LEVELS, MAX_STEPS, MIP_Q,
                            SECTORS, SOLID)
from .camera import background, check_camera, fit_camera_device, header_constants
from .gbuffer import LOCAL, check_float, float32_input

AUTO_PIXELS = 1 << 17  # quality="auto" probes a copy of about this many pixels
TUNING_FILE = "ssao_tuning.json"


@dataclass(frozen=True)
class Tuning:
    """The fitted and fixed internals of :func:`ssao` for one sample count: not a user
    setting (:func:`ssao` resolves it), but what the calibration fits and the benchmarks
    vary (:func:`ssao_tuned`).

    Lengths are in units of the ray length (``radius``). ``intensity``, ``scale`` and
    ``bias`` are the defaults of the public parameters of the same names.
    """

    intensity: float = 1.0     # occlusion scale
    scale: float = 0.0         # an occluder's thickness is divided by 1 + scale d / radius
    bias: float = 0.0          # elevation sine above the tangent plane an occluder needs
    contrast: float = 0.0      # tone curve v + contrast v (1 - v) of the occlusion v
    radius_mult: float = 1.0   # sampling radius / ray length
    spacing: float = 0.0       # step k at u ((1 - spacing) + spacing u), u = (k + jitter) / steps
    thick_k: float = 2.0       # a curved surface's thickness = thick_k / its largest normal
    thick_min: float = 0.05    # change per unit length (at least thick_min x radius); a
    flat_radius: float = 4.0   # radius of curvature past flat_radius x radius counts as
    thick_max: float = 0.5     # flat, and has thick_max x radius
    chord_k: float = 2.0       # a doubly convex surface (both principal radii below
    chord_radius: float = 2.0  # chord_radius x radius): chord_k n.V / curvature along the view
    link: float = 1.0          # consecutive occluders are one surface where the depth midway is
                               # within link x their larger thickness of a line (0: off)
    # screen radius clamp, a fraction of the larger image side (no clamp, 1.0, was tried:
    # better on the fit part, worse on the unseen interiors; README, SSAO shortfalls)
    max_radius: float = 0.5
    far: float = FAR_DEFAULT   # depth beyond this is background
    mips: bool = True          # far samples read decimated depth levels
    lanes: int = 0             # pixels per work-item of ssao_main, 8 or 16; 0: the device's
    build_flags: str = ""      # extra build options of ssao_main (benchmarks)

    FITTED = ("intensity", "contrast", "radius_mult", "spacing", "thick_k", "thick_min",
              "flat_radius", "thick_max", "chord_k", "chord_radius", "link")

    def replace(self, **kw) -> "Tuning":
        """A copy with fields replaced (unknown names are a UsageError)."""
        bad = set(kw) - {f.name for f in dataclasses.fields(self)}
        if bad:
            raise UsageError(f"ssao tuning: unknown fields {sorted(bad)}")
        return dataclasses.replace(self, **kw)


@lru_cache(maxsize=1)
def tuning_table() -> dict:
    """The calibration's data file (``ssao_tuning.json`` in this package)."""
    return json.loads(resources.files("gpgpu_fx.effects").joinpath(TUNING_FILE).read_text())


def tuning(samples: int = 16, back: bool = False) -> Tuning:
    """The calibrated :class:`Tuning` of a sample count (the nearest count the table has),
    with or without the back-face buffer."""
    table = tuning_table()["back" if back else "front"]
    best = min(table, key=lambda k: (abs(int(k) - samples), -int(k)))
    return Tuning(**table[best])


def _records() -> dict[str, int]:
    return header_constants("ssao_records.h")


def depth_levels(w: int, h: int, max_offset_px: float) -> list[tuple[int, int, int]]:
    """(offset, width, height) in pixels of the decimated depth levels ssao_main reads
    for sample offsets up to ``max_offset_px`` pixels: level L (2^L-pixel grid) serves
    offsets of at least 2^(MIP_Q + L) pixels, so small screen radii read level 0 only."""
    n = sum(max_offset_px >= 2 ** (MIP_Q + k) for k in range(1, MAX_LEVELS + 1))
    out, off = [], 0
    for lv in range(n + 1):
        lw, lh = -(-w // 2 ** lv), -(-h // 2 ** lv)
        out.append((off, lw, lh))
        off += lw * lh
    return out


@dataclass
class _Level:
    """The (z, thickness) layout of one resolution level as a chain of decimated levels in
    one buffer (level 0 first), and the chain's table for ssao_main."""

    w: int
    h: int
    zt: DeviceImage
    levels: list[tuple[int, int, int]]

    @property
    def nlev(self) -> int:
        return len(self.levels) - 1


def _launch_decimate(dev: Device, src, src_off: int, ch: int, sw: int, w: int, h: int, k: int,
                     dst, dst_off: int, label: str) -> None:
    """ssao_decimate: every k-th pixel of every k-th row of a ch-channel image (rows sw
    wide, from element src_off of buffer src) into w x h pixels at element dst_off of dst."""
    dev.launch(dev.kernel("ssao.cl", "ssao_decimate", base_options()), (w, h), LOCAL, src, np.int32(src_off),
               np.int32(ch), np.int32(sw), np.int32(w), np.int32(h), np.int32(k), dst,
               np.int32(dst_off), label=label)


def _level(dev: Device, pos: DeviceImage, depth: DeviceImage | None, nrm: DeviceImage | None,
           back: DeviceImage | None, step: int, far: float, cam, prm, max_offset_px: float) -> _Level:
    """View depth and thickness of a level (``step`` 2: half resolution): ssao_prep, the
    thickness (from the back faces, or from curvature when ``nrm`` is given; neither:
    depth only), and the depth levels for offsets up to ``max_offset_px``."""
    sh, sw = pos.height, pos.width
    w, h = -(-sw // step), -(-sh // step)
    levels = depth_levels(w, h, max_offset_px)
    total = levels[-1][0] + levels[-1][1] * levels[-1][2]
    zt = DeviceImage.empty((1, 2 * total), np.float32, dev)
    dev.launch(dev.kernel("ssao.cl", "ssao_prep", base_options()), (w, h), LOCAL, pos.buffer, (depth or pos).buffer,
               np.int32(depth is not None), np.int32(pos.channels), np.int32(sw), np.int32(sh),
               np.int32(w), np.int32(h), np.int32(step), np.float32(far), cam, zt.buffer,
               label="ssao_prep")
    if back is not None:
        dev.launch(dev.kernel("ssao.cl", "ssao_back_thickness", base_options()), (w, h), LOCAL, back.buffer,
                   np.int32(back.channels), np.int32(sw), np.int32(sh), np.int32(step),
                   np.float32(far), cam, zt.buffer, np.int32(w), np.int32(h), label="ssao_thickness")
    elif nrm is not None:
        dev.launch(dev.kernel("ssao.cl", "ssao_thickness", base_options()), (-(-w // LANES), h), LOCAL, zt.buffer, nrm.buffer,
                   np.int32(nrm.channels), np.int32(sw), np.int32(step), cam, prm, np.int32(w),
                   np.int32(h), label="ssao_thickness")
    for lv, (off, lw, lh) in enumerate(levels[1:], 1):  # every 2^L-th pixel of level 0
        _launch_decimate(dev, zt.buffer, 0, 2, w, lw, lh, 2 ** lv, zt.buffer, 2 * off, "ssao_prep")
    return _Level(w, h, zt, levels)


_TABLES: dict[tuple, DeviceImage] = {}


def _table(dev: Device, key: tuple, make, dtype=np.float32):
    """A small constant table (``make()`` as ``dtype``) on ``dev``, uploaded once per key."""
    key = (id(dev), *key)
    img = _TABLES.get(key)
    if img is None:
        if len(_TABLES) > 64:
            _TABLES.clear()
        img = _TABLES[key] = DeviceImage.from_numpy(np.ascontiguousarray(make(), dtype), dev,
                                                    zero_copy=False)
    return img.buffer


def _levels_buffer(dev: Device, levels: list[tuple[int, int, int]]):
    """ssao_main's level table: the levels' pixel offsets, MAX_LEVELS + 1 int32 (their
    sizes follow from level 0's, see depth_levels)."""
    t = np.zeros((1, MAX_LEVELS + 1), np.int32)
    t[0, :len(levels)] = [off for off, _, _ in levels]
    return _table(dev, ("levels", *levels), lambda: t, np.int32)


def base_options() -> str:
    """Build options every kernel of ``ssao.cl`` needs (the shared constants)."""
    return f"-DSOLID={SOLID:g}f"


def main_lanes(dev: Device, tun: Tuning) -> int:
    """Pixels per work-item of ssao_main: the tuning's ``lanes`` if set, else 16 on a PoCL
    device whose native float vector is 16 wide (AVX-512) and 8 elsewhere
    (docs/pocl.md#explicit-vectors)."""
    if tun.lanes:
        return tun.lanes
    return 16 if dev.is_pocl and dev.cl_device.native_vector_width_float >= 16 else LANES


def main_options(steps: int, tun: Tuning, scale: bool, bias: bool, lanes: int = LANES) -> str:
    """Build options of ssao_main: the shared constants; the step count; the pixels per
    work-item; SCALE and BIAS, whether the article's scale and bias act (each costs a few
    operations per sample)."""
    return (f"{base_options()} -DSTEPS={steps} -DVL={lanes} -DMIP_Q={MIP_Q} "
            f"-DMAX_LEVELS={MAX_LEVELS} -DSECTORS={SECTORS} -DSCALE={int(scale)} "
            f"-DBIAS={int(bias)} -DLINK={int(tun.link > 0)} {tun.build_flags}").strip()


def param_record(tun: Tuning, radius: float, max_px: float, seed: int, intensity: float,
                 scale: float, bias: float, back: bool = False) -> np.ndarray:
    """The parameter record ssao_main and ssao_thickness read (layout:
    ``clkernels/ssao_records.h``), in world units."""
    o = _records()
    rec = np.zeros(o["PRM_N"], np.float32)
    rec[o["PRM_RADIUS"]] = radius * tun.radius_mult
    rec[o["PRM_RAY2"]] = radius * radius
    rec[o["PRM_MAX_PX"]] = max_px
    rec[o["PRM_INTENSITY"]] = intensity
    rec[o["PRM_SCALE"]] = scale / radius
    rec[o["PRM_BIAS"]] = bias
    rec[o["PRM_SPACING"]] = tun.spacing
    rec[o["PRM_CONTRAST"]] = tun.contrast
    rec[o["PRM_SEED_X"]], rec[o["PRM_SEED_Y"]] = noise_offsets(seed)
    rec[o["PRM_THICK_K"]] = tun.thick_k
    rec[o["PRM_THICK_MIN"]] = tun.thick_min * radius
    rec[o["PRM_THICK_MAX"]] = tun.thick_max * radius
    rec[o["PRM_THICK_FLAT"]] = tun.flat_radius * radius
    rec[o["PRM_CHORD_K"]] = tun.chord_k
    rec[o["PRM_CHORD_R"]] = tun.chord_radius * radius
    rec[o["PRM_LINK"]] = tun.link
    # with the exact thickness of a back-face buffer the link's tolerance is capped at the
    # flat thickness (fit split, 16 samples: pooled RMSE 0.048 capped, 0.076 not, 0.051 unlinked)
    rec[o["PRM_LINK_TMAX"]] = tun.thick_max * radius if back else SOLID
    return rec


def noise_offsets(seed: int) -> tuple[float, float]:
    """Pixel offsets of the noise pattern for a seed (whole pixels, small, so the noise
    keeps its float precision: 61 x 67 patterns)."""
    s = int(seed) & 0x7FFFFFFF
    return float((s * 7919) % 61), float((s * 104729 + s // 61) % 67)


def _check_tuning(tun: Tuning) -> None:
    if not tun.radius_mult > 0 or not math.isfinite(tun.radius_mult):
        raise UsageError(f"ssao: radius_mult must be positive, got {tun.radius_mult}")
    if not -1 <= tun.contrast <= 1:
        raise UsageError(f"ssao: contrast must be in [-1, 1], got {tun.contrast}")
    if not 0 <= tun.spacing <= 1:
        raise UsageError(f"ssao: spacing must be in [0, 1], got {tun.spacing}")
    if not 0 <= tun.link < math.inf:
        raise UsageError(f"ssao: link must be >= 0 and finite, got {tun.link}")
    if tun.lanes not in (0, 8, 16):
        raise UsageError(f"ssao: lanes must be 0, 8 or 16, got {tun.lanes}")
    if (not 0 < tun.thick_min <= tun.thick_max or not tun.thick_k > 0 or not tun.flat_radius > 0
            or not tun.chord_k > 0 or not tun.chord_radius > 0):
        raise UsageError("ssao: thickness needs 0 < thick_min <= thick_max, and thick_k, "
                         "flat_radius, chord_k, chord_radius > 0")


def _setting_cost(s: dict) -> float:
    """Relative cost per full-res pixel of a setting, in units of one full-res sample:
    about one sample's worth of set-up, a quarter of the samples plus the upsampling at
    half resolution, and a fraction of a sample per blur tap."""
    c = 1.0 + (s["samples"] / 4 + 0.3 + 2.0 if s["half_res"] else s["samples"])
    return c + (0.35 * (2 * s["blur"] + 1) if s["blur"] else 0.0)


_AUTO_SETTINGS = [dict(samples=s, half_res=hr, blur=b)
                  for s in (4, 8, 12, 16, 24, 32) for hr in (True, False) for b in (0, 2, 4)]


def _decimate(img, k: int):
    """Every ``k``-th pixel of every ``k``-th row: on the device for a DeviceImage (no
    download), by slicing for numpy; None stays None."""
    if img is None or k == 1:
        return img
    if not isinstance(img, DeviceImage):
        return np.ascontiguousarray(np.asarray(img, np.float32)[::k, ::k])
    check_float(img, "input", 1)
    h, w = -(-img.height // k), -(-img.width // k)
    out = DeviceImage.empty((h, w) if img.channels == 1 else (h, w, img.channels), np.float32, img.device)
    _launch_decimate(img.device, img.buffer, 0, img.channels, img.width, w, h, k, out.buffer, 0,
                     "ssao_auto")
    return out


def auto_quality(position, normal, *, error_budget: float = 0.03, **kw) -> dict:
    """The cheapest setting of ``_AUTO_SETTINGS`` meeting ``error_budget``.

    The error of each setting is estimated as its RMSE (foreground pixels) against a
    32-sample run with blur 2, both on a copy of the G-buffer decimated to about
    ``AUTO_PIXELS`` pixels (every k-th pixel, k >= 2, so the screen radius shrinks with
    it; made on the device for DeviceImage input): "model no more than a scene needs".
    Settings are tried cheapest first and the first within budget wins. Returns the
    setting plus ``estimated_rmse`` and the decimation ``k``. ``kw``: the other
    :func:`ssao` parameters (``samples``, ``half_res``, ``blur`` and ``quality`` are
    ignored).
    """
    h, w = (position.height, position.width) if isinstance(position, DeviceImage) else np.shape(position)[:2]
    k = max(2, math.ceil(math.sqrt(h * w / AUTO_PIXELS)))
    kw = {n: v for n, v in kw.items() if n not in ("samples", "half_res", "blur", "quality")}
    # without fov_y the projection is derived from the small buffer itself, which divides
    # the focal length by k with the image
    small = dict(kw, depth=_decimate(kw.get("depth"), k), back_position=_decimate(kw.get("back_position"), k))
    ps, ns = _decimate(position, k), _decimate(normal, k)
    zs = as_numpy(small["depth"] if small["depth"] is not None else ps)
    zs = np.abs(zs if zs.ndim == 2 else zs[..., 2])  # |z|: a -z camera's depth is negative
    fg = ~background(zs, tuning().far)
    if not fg.any():
        return dict(samples=4, half_res=True, blur=0, estimated_rmse=0.0, k=k)
    ref = as_numpy(ssao(ps, ns, samples=32, blur=2, **small))
    for s in sorted(_AUTO_SETTINGS, key=_setting_cost):
        est = as_numpy(ssao(ps, ns, samples=s["samples"], half_res=s["half_res"], blur=s["blur"], **small))
        err = float(np.sqrt(np.mean((est[fg] - ref[fg]) ** 2)))
        if err <= error_budget:
            return dict(s, estimated_rmse=err, k=k)
    return dict(samples=32, half_res=False, blur=2, estimated_rmse=0.0, k=k)


@register("ssao", inputs=("position", "normal"), optional_inputs=("depth", "back_position"))
def ssao(
    position,
    normal,
    *,
    samples: int = 16,
    radius: float = 1.0,
    depth=None,
    fov_y: float | None = None,
    back_position=None,
    blur: int = 2,
    half_res: bool = False,
    quality: Literal["auto"] | None = None,
    error_budget: float = 0.03,
    seed: int = 0,
    intensity: float | None = None,
    scale: float | None = None,
    bias: float | None = None,
    device: Device | None = None,
):
    """Ambient occlusion of a G-buffer, 1 = open, 0 = fully occluded.

    Parameters
    ----------
    position, normal
        H x W x 3 (or more channels) float32 positions and normals, numpy or
        :class:`DeviceImage`. View space (no ``depth``): the canonical camera looks down
        +z with x right and y down; D3D and Unity (y up) and OpenGL and Blender (-z
        forward, y up) buffers work too, the axis signs are fitted with the projection.
        With ``depth`` they are world space instead: the transform to view space is
        fitted from P and the depth. The camera is fitted on the device, so a
        DeviceImage call moves no pixels to the host.
    samples
        Depth samples per pixel, a multiple of 4 from 4 to 32: one slice per pixel,
        ``samples / 2`` steps on each of its sides.
    radius
        Ray length in world units: AO counts occluders within this distance, as a
        renderer's AO distance (Cycles' ``ao_distance``).
    depth
        Optional H x W planar view depth (world units) for world-space P/N.
    fov_y
        Vertical field of view in degrees (square pixels, centred principal point);
        default: derived from the buffer.
    back_position
        Optional positions of the nearest back faces (same space as ``position``): the
        occluders' thickness is then exact instead of estimated from curvature.
    blur
        Radius in pixels of the depth-aware separable bilateral blur that removes the
        sampling noise; 0 = none.
    half_res
        Compute at half resolution and upsample depth-aware.
    quality
        ``"auto"``: the cheapest (samples, half_res, blur) whose error against a
        32-sample run on a decimated copy (about 480x270) is within ``error_budget``
        (RMSE); overrides ``samples``, ``half_res`` and ``blur`` (:func:`auto_quality`).
    error_budget
        RMSE budget of ``quality="auto"``.
    seed
        Offset of the noise pattern; the same seed gives bit-identical output.
    intensity
        Advanced: occlusion is multiplied by it (the article's intensity). None: the
        calibrated value.
    scale
        Advanced: an occluder at distance d has its thickness divided by
        ``1 + scale * d / radius`` (the role of the article's ``1 / (1 + d scale)``);
        only ever lessens occlusion. None: calibrated (0).
    bias
        Advanced: a sample occludes only above this sine of elevation over the pixel's
        tangent plane (the article's bias); only ever lessens occlusion. None:
        calibrated (0).
    device
        Device for numpy input.

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32 H x W AO, 1 = open, 0 = fully occluded; background pixels 1.
    """
    if not (np.isfinite(error_budget) and error_budget > 0):
        raise UsageError(f"ssao: error_budget must be a finite RMSE above 0, got {error_budget}")
    if quality is not None:
        if quality != "auto":
            raise UsageError(f"ssao: quality must be None or 'auto', got {quality!r}")
        pick = auto_quality(position, normal, radius=radius, depth=depth, fov_y=fov_y,
                            back_position=back_position, seed=seed, error_budget=error_budget,
                            intensity=intensity, scale=scale, bias=bias, device=device)
        samples, half_res, blur = pick["samples"], pick["half_res"], pick["blur"]
    samples = _check_samples(samples)
    return ssao_tuned(position, normal, tuning(samples, back_position is not None), samples=samples,
                      radius=radius, depth=depth, fov_y=fov_y, back_position=back_position,
                      blur=blur, half_res=half_res, seed=seed, intensity=intensity, scale=scale,
                      bias=bias, device=device)


def _check_samples(samples) -> int:
    s = int(samples)
    if s < 4 or s > 2 * MAX_STEPS or s % 4:
        raise UsageError(f"ssao: samples must be a multiple of 4 from 4 to 32, got {samples}")
    return s


def ssao_tuned(position, normal, tun: Tuning, *, samples: int = 16, radius: float = 1.0,
               depth=None, fov_y: float | None = None, back_position=None, blur: int = 2,
               half_res: bool = False, seed: int = 0, intensity: float | None = None,
               scale: float | None = None, bias: float | None = None,
               device: Device | None = None):
    """:func:`ssao` with an explicit :class:`Tuning` (the calibration and the benchmarks:
    the fitted internals are not a user setting). Same parameters, no ``quality``."""
    samples = _check_samples(samples)
    if not radius > 0 or not math.isfinite(radius):
        raise UsageError(f"ssao: radius must be a positive number of world units, got {radius}")
    blur = int(blur)
    if blur < 0 or blur > 16:
        raise UsageError(f"ssao: blur radius must be 0..16 pixels, got {blur}")
    _check_tuning(tun)
    intensity = tun.intensity if intensity is None else float(intensity)
    scale = tun.scale if scale is None else float(scale)
    bias = tun.bias if bias is None else float(bias)
    if not intensity >= 0 or not math.isfinite(intensity):
        raise UsageError(f"ssao: intensity must be >= 0, got {intensity}")
    if not scale >= 0 or not math.isfinite(scale):
        raise UsageError(f"ssao: scale must be >= 0, got {scale}")
    if not -1 < bias < 1:
        raise UsageError(f"ssao: bias must be in (-1, 1), got {bias}")

    io = EffectIO(float32_input(position), device, "position")
    dev = io.device
    pos = io.image
    nrm = io.input(float32_input(normal), "normal")
    check_float(pos, "position", 3)
    check_float(nrm, "normal", 3)
    if nrm.shape[:2] != pos.shape[:2]:
        raise UsageError(f"ssao: normal is {nrm.shape[:2]}, position {pos.shape[:2]}")
    dimg = None
    if depth is not None:
        dimg = io.input(float32_input(depth), "depth")
        if dimg.shape[:2] != pos.shape[:2] or dimg.channels != 1:
            raise UsageError(f"ssao: depth must be H x W matching position, got {dimg.shape}")
    bimg = None
    if back_position is not None:
        bimg = io.input(float32_input(back_position), "back_position")
        check_float(bimg, "back_position", 3)
        if bimg.shape[:2] != pos.shape[:2]:
            raise UsageError("ssao: back_position must match position in size")
    h, w = pos.height, pos.width

    # the camera is fitted on the device for every input (no pixel download, the queue
    # never waits; numpy and DeviceImage calls give identical output); numpy callers get
    # a degenerate fit as a one-line error (a 96-byte read: their result comes back anyway)
    cam_img = fit_camera_device(dev, pos, dimg, tun.far, fov_y)
    if not isinstance(position, DeviceImage):
        check_camera(cam_img.to_numpy()[0], depth is not None)
    cam = cam_img.buffer

    step = 2 if half_res else 1
    max_px = tun.max_radius * max(h, w) / step
    prm_host = param_record(tun, radius, max_px, seed, intensity, scale, bias, bimg is not None)
    prm = _table(dev, ("prm", prm_host.tobytes()), lambda: prm_host[None])
    reach = max_px if tun.mips else 0.0
    full = _level(dev, pos, dimg, None if half_res else nrm, None if half_res else bimg, 1, tun.far,
                  cam, prm, 0.0 if half_res else reach)
    lvl = _level(dev, pos, dimg, nrm, bimg, 2, tun.far, cam, prm, reach) if half_res else full
    out = io.output((h, w), np.float32)
    direct = not half_res and not blur
    ao = out if direct else DeviceImage.empty((lvl.h, lvl.w), np.float32, dev)
    lanes = main_lanes(dev, tun)
    k = dev.kernel("ssao.cl", "ssao_main", main_options(samples // 2, tun, scale > 0, bias != 0, lanes))
    dev.launch(k, (-(-lvl.w // lanes), lvl.h), LOCAL, lvl.zt.buffer, nrm.buffer,
               np.int32(nrm.channels), np.int32(w), np.int32(step), cam, prm, np.int32(lvl.w),
               np.int32(lvl.h), _levels_buffer(dev, lvl.levels), np.int32(lvl.nlev), ao.buffer,
               label="ssao_main")
    inv_sz = np.float32(1.0 / DEPTH_SIGMA)
    if half_res:
        target = out if not blur else DeviceImage.empty((h, w), np.float32, dev)
        dev.launch(dev.kernel("ssao.cl", "ssao_upsample", base_options()), (w, h), LOCAL, ao.buffer, lvl.zt.buffer,
                   np.int32(lvl.w), np.int32(lvl.h), full.zt.buffer, np.int32(w), np.int32(h),
                   inv_sz, target.buffer, label="ssao_upsample")
        ao = target
    if blur:
        tmp = DeviceImage.empty((h, w), np.float32, dev)
        opt = f"{base_options()} -DBLUR_R={blur} -DVL={lanes}"
        grid = (-(-w // lanes), h)
        for name, a, b in (("ssao_blur_h", ao, tmp), ("ssao_blur_v", tmp, out)):
            dev.launch(dev.kernel("ssao.cl", name, opt), grid, LOCAL, a.buffer, full.zt.buffer,
                       np.int32(w), np.int32(h), inv_sz, b.buffer, label=name)
    return io.result(out)
