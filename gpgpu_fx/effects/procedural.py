"""Procedural noise from one small description: lattice type, fractal, domain warp.

:class:`Noise` says what to render (``type``, ``frequency``, ``seed``, ``fractal``,
``warp``, ...); :func:`noise` renders it as an image (the registered effect, so a pipeline
TOML names the same fields as ``params``), :meth:`Noise.at` at arbitrary points, and the
CLI's ``gpgpu-fx noise --type ...`` builds one from its options.

Types
-----
``value``, ``value_cubic``, ``perlin`` (gradient noise with unit gradients and Perlin's
quintic fade), ``opensimplex2`` and ``opensimplex2s`` (K.jpg's OpenSimplex2 family on the
triangular simplex lattice; 2S is the smoother variant with the larger kernel), and
``cellular`` (:func:`gpgpu_fx.cellular`'s exact search, evaluated at the noise's
coordinates). Every lattice type is divided by its derived bound, so values lie in
[-1, 1]. Hashes differ from FastNoise Lite's, so values do too; the look does not.

Fractals and warps
------------------
FastNoise Lite's semantics (see :mod:`gpgpu_fx.reference.procedural`): ``fbm``,
``ridged``, ``pingpong`` over ``octaves`` with ``lacunarity``, ``gain`` and
``weighted_strength``; domain warp ``single``, ``progressive`` or ``independent``, by any
lattice type (``warp_type``: ``opensimplex2`` is the simplex warp, ``perlin`` the gradient
warp), displacing coordinates by at most ``warp_amp`` coordinate units.

Coordinates
-----------
Coordinate units are pixels: pixel (j, i) of an image is the point
``(i + 0.5 + offset_x, j + 0.5 + offset_y)``, and a lattice type samples that point times
``frequency`` (FastNoise Lite's convention). ``tileable`` rounds each octave's (and each
warp octave's) frequency to a whole number of cells across the image so the image wraps;
the simplex lattice has no rectangular period, so OpenSimplex2/2S cannot tile.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import weakref
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._noise_tables import (FRACTALS, LATTICE_TYPES, WARPS, fractal_bounding, gradients2,
                             lattice_plan, procedural_defines)
from ..errors import UsageError
from ..image import DeviceImage
from ..registry import register
from ..runtime import Device, chunk_grid, cl, get_device
from .noise import _row_grid

NoiseType = Literal["value", "value_cubic", "perlin", "opensimplex2", "opensimplex2s",
                    "cellular"]
Fractal = Literal["none", "fbm", "ridged", "pingpong"]
Warp = Literal["none", "single", "progressive", "independent"]
WarpType = Literal["value", "value_cubic", "perlin", "opensimplex2", "opensimplex2s"]
TYPES = LATTICE_TYPES + ("cellular",)
MAX_OCTAVES = 16
_CL = "procedural.cl"
# float32 coordinates hold no fraction beyond this
_MAX_COORD = float(2**24)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise UsageError(f"noise {name} must be one of {', '.join(allowed)}; got {value!r}")
    return value


def _number(name: str, value: Any, lo: float | None = None, hi: float | None = None,
            positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"noise {name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (positive and not v > 0) or (lo is not None and v < lo) or \
            (hi is not None and v > hi):
        rng = "> 0" if positive else f"in [{lo}, {hi}]" if lo is not None and hi is not None \
            else f">= {lo}" if lo is not None else "finite"
        raise UsageError(f"noise {name} must be a finite number {rng}, got {value!r}")
    return v


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or \
            not 1 <= int(value) <= MAX_OCTAVES:
        raise UsageError(f"noise {name} must be a whole number 1..{MAX_OCTAVES}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Noise:
    """A noise description: what :func:`noise` renders.

    Parameters
    ----------
    type
        ``value``, ``value_cubic``, ``perlin``, ``opensimplex2`` (default),
        ``opensimplex2s`` or ``cellular``.
    frequency
        Lattice cells per coordinate unit (pixel) of the first octave (FastNoise Lite's
        frequency; default 0.01).
    seed
        Any integer; octave o uses seed + o.
    fractal
        ``none`` (default), ``fbm``, ``ridged`` or ``pingpong``.
    octaves, lacunarity, gain
        Fractal octaves (1..16), frequency factor and weight factor per octave.
    weighted_strength
        0..1: how much a loud octave damps the next ones (FastNoise Lite's).
    ping_pong_strength
        Scale of the ping-pong fold (> 0).
    warp
        Domain warp: ``none`` (default), ``single``, ``progressive`` or ``independent``.
    warp_type
        The lattice type that displaces coordinates (default ``opensimplex2``, the simplex
        warp; ``perlin`` is the gradient warp).
    warp_amp
        Largest displacement, in coordinate units (pixels).
    warp_frequency
        Frequency of the warp's first octave (None: ``frequency``).
    warp_octaves
        Octaves of a fractal warp (progressive, independent); lacunarity and gain are the
        fractal's.
    tileable
        Round each octave to whole cells across the image so it wraps (not for the
        simplex types; cellular tiles through its cells).
    cellular_return, cellular_metric, jitter
        Cellular only: the feature (see :func:`gpgpu_fx.cellular`), metric and jitter.
    """

    type: NoiseType = "opensimplex2"
    frequency: float = 0.01
    seed: int = 0
    fractal: Fractal = "none"
    octaves: int = 3
    lacunarity: float = 2.0
    gain: float = 0.5
    weighted_strength: float = 0.0
    ping_pong_strength: float = 2.0
    warp: Warp = "none"
    warp_type: WarpType = "opensimplex2"
    warp_amp: float = 30.0
    warp_frequency: float | None = None
    warp_octaves: int = 3
    tileable: bool = False
    cellular_return: str = "f1"
    cellular_metric: str = "euclidean"
    jitter: float = 1.0

    def __post_init__(self) -> None:
        _choice("type", self.type, TYPES)
        _choice("fractal", self.fractal, FRACTALS)
        _choice("warp", self.warp, WARPS)
        _choice("warp_type", self.warp_type, LATTICE_TYPES)
        _number("frequency", self.frequency, positive=True)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise UsageError(f"noise seed must be an integer, got {self.seed!r}")
        _count("octaves", self.octaves)
        _count("warp_octaves", self.warp_octaves)
        _number("lacunarity", self.lacunarity, positive=True)
        _number("gain", self.gain, positive=True)
        _number("weighted_strength", self.weighted_strength, 0.0, 1.0)
        _number("ping_pong_strength", self.ping_pong_strength, positive=True)
        _number("warp_amp", self.warp_amp, lo=0.0)
        if self.warp_frequency is not None:
            _number("warp_frequency", self.warp_frequency, positive=True)
        if self.tileable and self.type in ("opensimplex2", "opensimplex2s"):
            raise UsageError(f"{self.type} cannot tile (the simplex lattice has no rectangular "
                             "period); use value, value_cubic, perlin or cellular")
        if self.tileable and self.warp != "none" and \
                self.warp_type in ("opensimplex2", "opensimplex2s"):
            raise UsageError("a tileable warp needs warp_type value, value_cubic or perlin")
        if self.type == "cellular" and self.fractal != "none":
            raise UsageError("cellular noise takes no fractal (use fractal='none')")
        for name in ("lacunarity", "gain"):  # geometric series must stay finite
            with np.errstate(over="ignore"):
                top = float(np.float64(getattr(self, name)) ** (MAX_OCTAVES - 1))
            if not math.isfinite(top) and self._octaves_used(name) > 1:
                raise UsageError(f"noise {name} {getattr(self, name)} overflows over the octaves")

    def _octaves_used(self, name: str) -> int:
        n = self.octaves if self.fractal != "none" else 1
        if self.warp in ("progressive", "independent"):
            n = max(n, self.warp_octaves)
        return n

    # -- descriptions as data ---------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Noise":
        """A Noise from a mapping of its fields (a TOML table); unknown keys are refused."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise UsageError(f"unknown noise field(s) {', '.join(unknown)}; fields: "
                             f"{', '.join(sorted(names))}")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        """The fields that differ from the defaults."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) != f.default}

    def replace(self, **changes: Any) -> "Noise":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    # -- rendering ----------------------------------------------------------------------------
    def image(self, shape, *, offset=(0.0, 0.0), to_device: bool = False,
              device: Device | None = None):
        """Render an ``H x W`` float32 image in [-1, 1] (cellular: its raw feature).

        Parameters
        ----------
        shape
            ``(height, width)``.
        offset
            ``(x, y)`` coordinate of the image's top-left corner.
        to_device
            Return a :class:`DeviceImage` instead of numpy.
        device
            OpenCL device (the default device when omitted).
        """
        h, w = _shape(shape)
        ox, oy = _offset(offset, max(h, w))
        dev = device or get_device()
        plans = self._plans((h, w), max(abs(ox), abs(oy)) + max(h, w) + 1.0)
        if self.type == "cellular":
            return _cellular_image(self, (h, w), (ox, oy), plans, to_device, dev)
        out = DeviceImage.empty((h, w), np.float32, dev, host_backed=not to_device)
        gsz, lsz, seg = _row_grid(h, w, dev)
        with self._scratch(dev, h * w) as (amp, wx, wy):
            dev.launch(self._kernel(dev, "proc_image"), gsz, lsz, out.buffer, amp, wx, wy,
                       np.int32(w), np.int32(h), np.int32(seg), np.float32(ox), np.float32(oy),
                       *self._args(dev, plans), label=f"noise {self.type}")
        return out if to_device else out.to_numpy()

    def at(self, x, y, *, device: Device | None = None) -> np.ndarray:
        """The noise at arbitrary points (coordinate units, broadcast; float32 result).

        Tileable descriptions need an image size to tile over, so they are refused here.
        """
        if self.tileable:
            raise UsageError("Noise.at evaluates untiled noise; set tileable=False")
        bx, by = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
        shape = bx.shape
        xs = np.ascontiguousarray(bx, np.float32).ravel()
        ys = np.ascontiguousarray(by, np.float32).ravel()
        n = xs.size
        if n == 0:
            return np.empty(shape, np.float32)
        top = max(float(np.abs(xs).max()), float(np.abs(ys).max())) + 1.0
        if not math.isfinite(top) or top >= _MAX_COORD:
            raise UsageError("noise points must be finite and within +-2^24 coordinate units")
        dev = device or get_device()
        plans = self._plans((1, 1), top)
        if self.type == "cellular":
            raise UsageError("Noise.at does not evaluate cellular; use gpgpu_fx.cellular_at")
        sx = DeviceImage.from_numpy(xs.reshape(1, -1), dev)
        sy = DeviceImage.from_numpy(ys.reshape(1, -1), dev)
        out = DeviceImage.empty((1, n), np.float32, dev, host_backed=True)
        g, l, chunk = chunk_grid(n, dev)
        with self._scratch(dev, n) as (amp, wx, wy):
            dev.launch(self._kernel(dev, "proc_points"), g, l, sx.buffer, sy.buffer, out.buffer,
                       amp, wx, wy, np.int32(n), np.int32(chunk), *self._args(dev, plans),
                       label=f"noise points {self.type}")
        return out.to_numpy().reshape(shape)

    # -- internals ------------------------------------------------------------------------------
    @contextlib.contextmanager
    def _scratch(self, dev: Device, n: int):
        """Pooled per-sample buffers (weight, warped x, warped y); 4-byte stand-ins for those
        this description does not use."""
        sizes = (4 * n if self.fractal != "none" else 4,
                 4 * n if self.warp != "none" else 4, 4 * n if self.warp != "none" else 4)
        bufs = [dev.alloc(b) for b in sizes]
        try:
            yield bufs
        finally:
            for buf, b in zip(bufs, sizes):
                dev.release(buf, b)

    def _plans(self, shape, extent: float):
        """(noise octaves, warp octaves) rows (freq x, freq y, period x, period y), checked to
        keep every lattice coordinate a float32 can resolve."""
        n_oct = self.octaves if self.fractal != "none" else 1
        plan = lattice_plan(shape, self.frequency, n_oct, self.lacunarity, self.tileable)
        wplan: list = []
        if self.warp != "none":
            wf = self.frequency if self.warp_frequency is None else self.warp_frequency
            w_oct = 1 if self.warp == "single" else self.warp_octaves
            wplan = lattice_plan(shape, wf, w_oct, self.lacunarity, self.tileable)
        reach = extent + (self.warp_amp if self.warp != "none" else 0.0)
        for fx, fy, _, _ in plan + wplan:
            top = max(fx, fy) * reach
            if not math.isfinite(top) or top >= _MAX_COORD:
                raise UsageError("the finest octave reaches lattice coordinates beyond 2^24 "
                                 "(float32 keeps no fraction there): lower the frequency, "
                                 "octaves, lacunarity or offset")
        return plan, wplan

    def _kernel(self, dev: Device, name: str):
        wtype = self.warp_type if self.warp != "none" else "value"
        ntype = self.type if self.type != "cellular" else "value"
        opts = procedural_defines(ntype, wtype, self.fractal, self.warp, self.tileable)
        return dev.kernel(_CL, name, opts)

    def _args(self, dev: Device, plans) -> tuple:
        plan, wplan = plans
        n_oct = len(plan)
        fp = np.array([fractal_bounding(n_oct, self.gain), self.gain, self.weighted_strength,
                       self.ping_pong_strength], np.float32).view(cl.cltypes.float4)[0]
        wamp = self.warp_amp * (1.0 if self.warp == "single"
                                else fractal_bounding(max(len(wplan), 1), self.gain))
        wp = np.array([wamp, self.gain], np.float32).view(cl.cltypes.float2)[0]
        return (_grad_buffer(dev), _const(dev, plan), np.int32(n_oct), fp,
                np.uint32(int(self.seed) & 0xFFFFFFFF), _const(dev, wplan or [(0, 0, 0, 0)]),
                np.int32(len(wplan)), wp)


def _const(dev: Device, rows) -> "cl.Buffer":
    arr = np.ascontiguousarray(np.array(rows, np.float32).reshape(-1, 4))
    return cl.Buffer(dev.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=arr)


_GRADS: "weakref.WeakKeyDictionary[Device, cl.Buffer]" = weakref.WeakKeyDictionary()


def _grad_buffer(dev: Device) -> "cl.Buffer":
    """The gradient table (x components, then y), one buffer per device."""
    buf = _GRADS.get(dev)
    if buf is None:
        g = gradients2()
        buf = _GRADS[dev] = _const_flat(dev, np.concatenate([g[:, 0], g[:, 1]]))
    return buf


def _const_flat(dev: Device, arr: np.ndarray) -> "cl.Buffer":
    return cl.Buffer(dev.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(arr, np.float32))


def _shape(shape) -> tuple[int, int]:
    try:
        h, w = (int(s) for s in shape)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"shape must be (height, width), got {shape!r}") from None
    if h <= 0 or w <= 0 or h * w >= 2**31 // 3:
        raise UsageError(f"shape must be positive and under 2^31 / 3 pixels, got {shape!r}")
    return h, w


def _offset(offset, size: int) -> tuple[float, float]:
    try:
        ox, oy = (float(v) for v in offset)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"offset must be (x, y) numbers, got {offset!r}") from None
    if not (math.isfinite(ox) and math.isfinite(oy)) or max(abs(ox), abs(oy)) + size >= _MAX_COORD:
        raise UsageError(f"offset must be finite and within +-2^24, got ({ox:g}, {oy:g})")
    return ox, oy


def _cellular_image(desc: Noise, shape, offset, plans, to_device: bool, dev: Device):
    """Cellular at the (possibly warped) pixel coordinates times the frequency."""
    from .cellular import cellular_at

    h, w = shape
    if desc.warp != "none":
        pos = [DeviceImage.empty((h, w), np.float32, dev, host_backed=True) for _ in range(2)]
        gsz, lsz, seg = _row_grid(h, w, dev)
        dev.launch(desc._kernel(dev, "proc_warp_image"), gsz, lsz, pos[0].buffer, pos[1].buffer,
                   np.int32(w),
                   np.int32(h), np.int32(seg), np.float32(offset[0]), np.float32(offset[1]),
                   *desc._args(dev, plans), label="noise warp")
        px, py = (p.to_numpy() for p in pos)
    else:
        px, py = (np.asarray(a, np.float32) for a in np.meshgrid(
            np.arange(w, dtype=np.float32) + np.float32(0.5) + np.float32(offset[0]),
            np.arange(h, dtype=np.float32) + np.float32(0.5) + np.float32(offset[1])))
    fx, fy, cx, cy = plans[0][0]
    pts = np.stack([px.ravel() * np.float32(fx), py.ravel() * np.float32(fy)], axis=-1)
    cells = (cx, cy) if desc.tileable else (1, 1)
    v = cellular_at(pts, cells, desc.cellular_return, desc.cellular_metric, desc.jitter,
                    "exact", tileable=desc.tileable, seed=desc.seed, device=dev)
    img = v.reshape(h, w)
    return DeviceImage.from_numpy(img, dev) if to_device else img


@register("noise", inputs=())
def noise(
    shape: tuple[int, int],
    type: NoiseType = "opensimplex2",
    frequency: float = 0.01,
    seed: int = 0,
    fractal: Fractal = "none",
    octaves: int = 3,
    lacunarity: float = 2.0,
    gain: float = 0.5,
    weighted_strength: float = 0.0,
    ping_pong_strength: float = 2.0,
    warp: Warp = "none",
    warp_type: WarpType = "opensimplex2",
    warp_amp: float = 30.0,
    warp_frequency: float | None = None,
    warp_octaves: int = 3,
    tileable: bool = False,
    cellular_return: str = "f1",
    cellular_metric: str = "euclidean",
    jitter: float = 1.0,
    offset: tuple[float, float] = (0.0, 0.0),
    to_device: bool = False,
    device: Device | None = None,
):
    """Render a :class:`Noise` description as an ``H x W`` float32 image.

    Parameters
    ----------
    shape
        ``(height, width)``.
    type, frequency, seed, fractal, octaves, lacunarity, gain, weighted_strength,
    ping_pong_strength, warp, warp_type, warp_amp, warp_frequency, warp_octaves, tileable,
    cellular_return, cellular_metric, jitter
        The fields of :class:`Noise`.
    offset
        ``(x, y)`` coordinate of the top-left corner.
    to_device
        Return a :class:`DeviceImage` instead of numpy.
    device
        OpenCL device (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32 in [-1, 1] (cellular: raw distances in cell units, or cell values).

    Examples
    --------
    >>> img = noise((256, 256), type="opensimplex2", fractal="ridged", octaves=5,
    ...             warp="progressive", warp_amp=20, seed=3)
    """
    desc = Noise(type=type, frequency=frequency, seed=seed, fractal=fractal, octaves=octaves,
                 lacunarity=lacunarity, gain=gain, weighted_strength=weighted_strength,
                 ping_pong_strength=ping_pong_strength, warp=warp, warp_type=warp_type,
                 warp_amp=warp_amp, warp_frequency=warp_frequency, warp_octaves=warp_octaves,
                 tileable=tileable, cellular_return=cellular_return,
                 cellular_metric=cellular_metric, jitter=jitter)
    return desc.image(shape, offset=offset, to_device=to_device, device=device)
