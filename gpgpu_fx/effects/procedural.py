"""Procedural noise from one small description: lattice type, fractal, domain warp.

:class:`Noise` says what to render (``type``, ``frequency``, ``seed``, ``fractal``,
``warp``, ...); :func:`noise` renders it as an ``(H, W)`` image or a ``(D, H, W)`` volume
(the registered effect, so a pipeline TOML names the same fields as ``params``),
:meth:`Noise.at` at arbitrary 2D or 3D points, and the CLI's ``gpgpu-fx noise --type ...``
builds one from its options. The description does not fix the dimension: the call does.

Types
-----
``value``, ``value_cubic``, ``perlin`` (gradient noise with unit gradients and Perlin's
quintic fade), ``opensimplex2`` and ``opensimplex2s`` (K.jpg's OpenSimplex2 family: in 2D
the triangular simplex lattice, in 3D the body-centred cubic lattice in FastNoise Lite's
default rotation; 2S is the smoother variant with the larger kernel), and ``cellular``
(:func:`gpgpu_fx.cellular`'s and :func:`gpgpu_fx.cellular3_at`'s exact search, evaluated
at the noise's coordinates). Every lattice type is divided by its derived bound, so values
lie in [-1, 1]. Hashes differ from FastNoise Lite's, so values do too; the look does not.
3D OpenSimplex2 keeps K.jpg's four vertices (the nearest two points of each cubic grid)
with the radius r^2 = 1/2 for which they are all that reach a point, so it is continuous;
K.jpg's and FastNoise Lite's 0.6 leaves small jumps (see ``gpgpu_fx._noise_tables``).

Fractals and warps
------------------
FastNoise Lite's semantics (see :mod:`gpgpu_fx.reference.procedural`): ``fbm``,
``ridged``, ``pingpong`` over ``octaves`` with ``lacunarity``, ``gain`` and
``weighted_strength``, for every type (cellular included: each octave contributes its raw
feature, where FastNoise Lite subtracts 1 from distances first); domain warp ``single``,
``progressive`` or ``independent``, by any lattice type (``warp_type``: ``opensimplex2`` is
the simplex warp, ``perlin`` the gradient warp), displacing coordinates by at most
``warp_amp`` coordinate units.

Coordinates
-----------
Coordinate units are pixels (voxels): pixel (j, i) of an image is the point
``(i + 0.5 + offset_x, j + 0.5 + offset_y)``, voxel (k, j, i) of a volume the point
``(i + 0.5, j + 0.5, k + 0.5) + offset``, and a lattice type samples that point times
``frequency`` (FastNoise Lite's convention). ``tileable`` rounds each octave's (and each
warp octave's) frequency to a whole number of cells across the image (volume) so it wraps
on every axis; the simplex lattices have no rectangular period, so OpenSimplex2/2S cannot
tile.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._noise_tables import (CELLULAR_FEATURES, CELLULAR_METRICS, FRACTALS, LATTICE_TYPES,
                             WARPS, fractal_bounding, gradients2, lattice_plan,
                             procedural_defines)
from ..errors import UsageError
from ..image import DeviceImage
from ..registry import register
from ..runtime import Device, chunk_grid, cl, get_device
from .noise import _cached, _const_buffer, _row_grid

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
        _choice("cellular_return", self.cellular_return, CELLULAR_FEATURES)
        _choice("cellular_metric", self.cellular_metric, CELLULAR_METRICS)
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
    def image(self, shape, *, offset=None, to_device: bool = False,
              device: Device | None = None):
        """Render an ``(H, W)`` image or a ``(D, H, W)`` volume, float32 in [-1, 1]
        (cellular: its raw feature).

        Parameters
        ----------
        shape
            ``(height, width)`` or ``(depth, height, width)``.
        offset
            Coordinate of the first sample's corner: ``(x, y)`` or ``(x, y, z)`` (default 0).
        to_device
            Return a :class:`DeviceImage` instead of numpy (a volume's slices stacked
            vertically: ``(D * H, W)``).
        device
            OpenCL device (the default device when omitted).
        """
        shape = _shape(shape)
        dims = len(shape)
        origin = _offset(offset, dims, max(shape))
        dev = device or get_device()
        plans = self._plans(shape, max(abs(v) for v in origin) + max(shape) + 1.0)
        d, h, w = (1,) * (3 - dims) + shape
        n = d * h * w
        gsz, lsz, seg = _row_grid(d * h, w, dev)
        grid = (np.int32(w), np.int32(h), np.int32(d), np.int32(seg),
                np.array(origin + (0.0,) * (4 - dims), np.float32).view(cl.cltypes.float4)[0])
        flat = (d * h, w)
        if self.type == "cellular":
            coords = self._warped(dev, "proc_grid", n, dims, plans, (gsz, lsz), grid) \
                if self.warp != "none" else \
                [np.ascontiguousarray(np.broadcast_to(c, shape), np.float32).ravel()
                 for c in _sample_grid(shape, origin)]
            out = self._cellular(dev, coords, dims, plans, flat)
        else:
            out = DeviceImage.empty(flat, np.float32, dev, host_backed=not to_device)
            with self._scratch(dev, n, dims) as (amp, wx, wy, wz):
                dev.launch(self._kernel(dev, "proc_grid", dims), gsz, lsz, out.buffer, amp, wx,
                           wy, wz, *grid, *self._args(dev, plans, dims),
                           label=f"noise {self.type} {dims}D")
        if to_device:
            return out
        return out.to_numpy().reshape(shape)

    def at(self, x, y=None, z=None, *, device: Device | None = None) -> np.ndarray:
        """The noise at arbitrary points, 2D or 3D (coordinate units; float32 result).

        Parameters
        ----------
        x, y, z
            Coordinate arrays (broadcast together; ``z`` given: 3D noise), or ``x`` alone
            an ``N x 2`` or ``N x 3`` array of points.
        device
            OpenCL device (the default device when omitted).

        Tileable descriptions need an image size to tile over, so they are refused here.
        """
        if self.tileable:
            raise UsageError("Noise.at evaluates untiled noise; set tileable=False")
        if y is None:
            pts = np.asarray(x, np.float64)
            if pts.ndim != 2 or pts.shape[1] not in (2, 3):
                raise UsageError(f"Noise.at(points) takes an N x 2 or N x 3 array, got shape "
                                 f"{pts.shape}")
            comps = list(pts.T)
        else:
            comps = [x, y] + ([] if z is None else [z])
        comps = np.broadcast_arrays(*(np.asarray(c, np.float64) for c in comps))
        shape = comps[0].shape if y is not None else comps[0].shape[:1]
        dims = len(comps)
        cs = [np.ascontiguousarray(c, np.float32).ravel() for c in comps]
        n = cs[0].size
        if n == 0:
            return np.empty(shape, np.float32)
        top = max(float(np.abs(c).max()) for c in cs) + 1.0
        if not math.isfinite(top) or top >= _MAX_COORD:
            raise UsageError("noise points must be finite and within +-2^24 coordinate units")
        if n >= 2**31 // 4:
            raise UsageError("at most 2^29 noise points per call")
        dev = device or get_device()
        plans = self._plans((1,) * dims, top)
        g, l, chunk = chunk_grid(n, dev)
        src = [DeviceImage.from_numpy(c.reshape(1, -1), dev) for c in cs]
        bufs = [s.buffer for s in src] + ([src[0].buffer] if dims == 2 else [])
        pts = (np.int32(n), np.int32(chunk))
        if self.type == "cellular":
            coords = self._warped(dev, "proc_points", n, dims, plans, (g, l), pts, bufs) \
                if self.warp != "none" else cs
            out = self._cellular(dev, coords, dims, plans, (1, n))
        else:
            out = DeviceImage.empty((1, n), np.float32, dev, host_backed=True)
            with self._scratch(dev, n, dims) as (amp, wx, wy, wz):
                dev.launch(self._kernel(dev, "proc_points", dims), g, l, *bufs, out.buffer, amp,
                           wx, wy, wz, *pts, *self._args(dev, plans, dims),
                           label=f"noise points {self.type} {dims}D")
        return out.to_numpy().reshape(shape)

    # -- internals ------------------------------------------------------------------------------
    @contextlib.contextmanager
    def _scratch(self, dev: Device, n: int, dims: int):
        """Pooled per-sample buffers (weight, warped x, y, z); 4-byte stand-ins for those
        this description does not use."""
        warp = self.warp != "none"
        sizes = (4 * n if self.fractal != "none" else 4, 4 * n if warp else 4,
                 4 * n if warp else 4, 4 * n if warp and dims == 3 else 4)
        bufs = [dev.alloc(b) for b in sizes]
        try:
            yield bufs
        finally:
            for buf, b in zip(bufs, sizes):
                dev.release(buf, b)

    def _plans(self, shape, extent: float):
        """(noise octaves, warp octaves) as ``lattice_plan`` rows, checked to keep every
        lattice coordinate a float32 can resolve."""
        n_oct = self.octaves if self.fractal != "none" else 1
        plan = lattice_plan(shape, self.frequency, n_oct, self.lacunarity, self.tileable)
        wplan: list = []
        if self.warp != "none":
            wf = self.frequency if self.warp_frequency is None else self.warp_frequency
            w_oct = 1 if self.warp == "single" else self.warp_octaves
            wplan = lattice_plan(shape, wf, w_oct, self.lacunarity, self.tileable)
        reach = extent + (self.warp_amp if self.warp != "none" else 0.0)
        for row in plan + wplan:
            top = max(row[:len(shape)]) * reach
            if not math.isfinite(top) or top >= _MAX_COORD:
                raise UsageError("the finest octave reaches lattice coordinates beyond 2^24 "
                                 "(float32 keeps no fraction there): lower the frequency, "
                                 "octaves, lacunarity or offset")
        return plan, wplan

    def _kernel(self, dev: Device, name: str, dims: int, warp_only: bool = False):
        """The kernel of this variant; the warp-only pass and the octave fold (cellular)
        are built with only the options they use, so variants share them."""
        wtype = self.warp_type if self.warp != "none" else "value"
        if warp_only:
            opts = procedural_defines("value", wtype, "none", self.warp, self.tileable, dims, True)
        elif name == "proc_accumulate":  # independent of the dimension: one build for both
            opts = procedural_defines("value", "value", self.fractal, "none", False)
        else:
            opts = procedural_defines(self.type, wtype, self.fractal, self.warp, self.tileable,
                                      dims)
        return dev.kernel(_CL, name, opts)

    def _fp(self, n_oct: int):
        return np.array([fractal_bounding(n_oct, self.gain), self.gain, self.weighted_strength,
                         self.ping_pong_strength], np.float32).view(cl.cltypes.float4)[0]

    def _args(self, dev: Device, plans, dims: int) -> tuple:
        plan, wplan = plans
        wamp = self.warp_amp * (1.0 if self.warp == "single"
                                else fractal_bounding(max(len(wplan), 1), self.gain))
        wp = np.array([wamp, self.gain], np.float32).view(cl.cltypes.float2)[0]
        return (_grad_buffer(dev), _octaves(dev, plan, dims), np.int32(len(plan)),
                self._fp(len(plan)), np.uint32(int(self.seed) & 0xFFFFFFFF),
                _octaves(dev, wplan, dims), np.int32(len(wplan)), wp)

    def _warped(self, dev: Device, name: str, n: int, dims: int, plans, grid, sizes,
                inputs=()) -> list[np.ndarray]:
        """The warped coordinates of every sample (host arrays x, y[, z]): the warp pass
        alone, for noises evaluated elsewhere (cellular)."""
        pos = [DeviceImage.empty((1, n), np.float32, dev, host_backed=True) for _ in range(dims)]
        wz = pos[2].buffer if dims == 3 else pos[0].buffer
        stand_in = dev.alloc(4)
        dev.launch(self._kernel(dev, name, dims, warp_only=True), *grid, *inputs, stand_in,
                   stand_in, pos[0].buffer, pos[1].buffer, wz, *sizes,
                   *self._args(dev, plans, dims), label="noise warp")
        dev.release(stand_in, 4)
        return [p.to_numpy().ravel() for p in pos]

    def _cellular(self, dev: Device, coords, dims: int, plans, shape) -> DeviceImage:
        """Cellular at coordinates times each octave's frequency, the octaves folded by the
        fractal on the device."""
        from .cellular import cellular3_at, cellular_at

        plan = plans[0]
        n = coords[0].size
        evaluate = cellular_at if dims == 2 else cellular3_at

        def octave(o: int) -> np.ndarray:
            freq, per = plan[o][:dims], plan[o][dims:]
            pts = np.stack([c * np.float32(f) for c, f in zip(coords, freq)], axis=-1)
            return evaluate(pts, per if self.tileable else (1,) * dims, self.cellular_return,
                            self.cellular_metric, self.jitter, "exact", tileable=self.tileable,
                            seed=int(self.seed) + o, device=dev)

        if self.fractal == "none":
            return DeviceImage.from_numpy(octave(0).reshape(shape), dev)
        out = DeviceImage.empty(shape, np.float32, dev, host_backed=True)
        amp = dev.alloc(4 * n)
        g, l, chunk = chunk_grid(n, dev)
        fold = self._kernel(dev, "proc_accumulate", dims)
        for o in range(len(plan)):
            # a dropped zero-copy image's host array is held until the queue has run (runtime)
            vals = DeviceImage.from_numpy(octave(o).reshape(1, -1), dev)
            dev.launch(fold, g, l, out.buffer, amp, vals.buffer, np.int32(n), np.int32(chunk),
                       np.int32(o), self._fp(len(plan)), label="noise cellular octave")
        dev.release(amp, 4 * n)  # in-order queue: a later user runs after these launches
        return out


def _grad_buffer(dev: Device) -> "cl.Buffer":
    """The 2D gradient table (x components, then y), one buffer per device (the 3D kernels
    compute their gradients from hash bits and ignore it)."""
    return _cached(dev, ("grad2",), lambda: np.asarray(gradients2().T.ravel(), np.float32))


def _octaves(dev: Device, rows, dims: int) -> "cl.Buffer":
    """Octave rows as the kernel's float8 (fx, fy, fz, 0, px, py, pz, 0)."""
    arr = np.zeros((max(len(rows), 1), 8), np.float32)
    for o, row in enumerate(rows):
        arr[o, :dims] = row[:dims]
        arr[o, 4:4 + dims] = row[dims:]
    return _const_buffer(dev, arr)


def _shape(shape) -> tuple[int, ...]:
    try:
        dims = tuple(int(s) for s in shape)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"shape must be (height, width) or (depth, height, width), got "
                         f"{shape!r}") from None
    if len(dims) not in (2, 3) or min(dims) <= 0 or math.prod(dims) >= 2**31 // 4:
        raise UsageError(f"shape must be 2 or 3 positive sizes, under 2^29 samples, got "
                         f"{shape!r}")
    return dims


def _offset(offset, dims: int, size: int) -> tuple[float, ...]:
    if offset is None:
        return (0.0,) * dims
    try:
        vals = tuple(float(v) for v in offset)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"offset must be {dims} numbers, got {offset!r}") from None
    if len(vals) != dims:
        raise UsageError(f"offset must be {dims} numbers for a {dims}D shape, got {offset!r}")
    if not all(math.isfinite(v) for v in vals) or max(abs(v) for v in vals) + size >= _MAX_COORD:
        raise UsageError(f"offset must be finite and within +-2^24, got {offset!r}")
    return vals


def _sample_grid(shape, origin) -> list[np.ndarray]:
    """Sample centres (x, y[, z]) of an image or volume, float32 as the kernel forms them."""
    sizes = shape[::-1]
    out = []
    for a, (m, o) in enumerate(zip(sizes, origin)):
        sh = [1] * len(shape)
        sh[len(shape) - 1 - a] = m
        out.append((np.arange(m, dtype=np.float32) + np.float32(0.5) + np.float32(o)).reshape(sh))
    return out


@register("noise", inputs=())
def noise(
    shape: tuple[int, ...],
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
    offset: tuple[float, ...] | None = None,
    to_device: bool = False,
    device: Device | None = None,
):
    """Render a :class:`Noise` description as an ``H x W`` image or ``D x H x W`` volume.

    Parameters
    ----------
    shape
        ``(height, width)`` or ``(depth, height, width)``.
    type, frequency, seed, fractal, octaves, lacunarity, gain, weighted_strength,
    ping_pong_strength, warp, warp_type, warp_amp, warp_frequency, warp_octaves, tileable,
    cellular_return, cellular_metric, jitter
        The fields of :class:`Noise`.
    offset
        ``(x, y)`` (or ``(x, y, z)``) coordinate of the first sample's corner (default 0).
    to_device
        Return a :class:`DeviceImage` instead of numpy (a volume as ``(D * H, W)``).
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
    >>> vol = noise((64, 64, 64), type="opensimplex2s", fractal="fbm", frequency=0.05)
    """
    desc = Noise(type=type, frequency=frequency, seed=seed, fractal=fractal, octaves=octaves,
                 lacunarity=lacunarity, gain=gain, weighted_strength=weighted_strength,
                 ping_pong_strength=ping_pong_strength, warp=warp, warp_type=warp_type,
                 warp_amp=warp_amp, warp_frequency=warp_frequency, warp_octaves=warp_octaves,
                 tileable=tileable, cellular_return=cellular_return,
                 cellular_metric=cellular_metric, jitter=jitter)
    return desc.image(shape, offset=offset, to_device=to_device, device=device)
