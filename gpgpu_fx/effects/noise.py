"""Gradient noise: Perlin's improved noise, 2D noise and fBm, dynamic ("moving") noise.

* :func:`improved_noise`: Ken Perlin's "Improving Noise" (SIGGRAPH 2002) with his
  permutation table, at any coordinates. ``precision="double"`` runs his algorithm in
  fp64 with no fused multiply-add, so its values are bit-identical to his reference;
  ``"float"`` splits each coordinate on the host in double into its lattice cell
  (mod the period 256) and fraction, so float32 keeps the fraction anywhere.
* :func:`perlin`: 2D gradient noise with the gradient set of Dan Nielsen's "Moving Noise"
  (gamedev.net, 2009), {(±1,±2), (±2,±1)}, normalised to [-1, 1] by that set's true
  maximum, as fBm over octaves, optionally tileable.
* :class:`DynamicNoise`: the article's moving noise. Each gradient-table entry walks a
  3-bit scale 0..7..0 on seeded coin tosses; its direction is re-chosen only while the
  scale is 0. The table update is a kernel; the permutation stays a separate table.
"""

from __future__ import annotations

import math
import os
import weakref
from typing import NamedTuple, Sequence

import numpy as np

from ..errors import UsageError
from ..image import DeviceImage
from .._noise_tables import (PERIOD, noise_defines, octaves_plan, permutation, static_table,
                             table_fields)
from ..registry import register
from ..runtime import Device, chunk_grid, cl, get_device

# max |noise| for the gradient set {(±1,±2), (±2,±1)} with full-scale gradients, reached
# at (0.5, 0.4551) of a cell and its mirror (the centre gives only 1.5): derived by
# gpgpu_fx.reference.noise.noise2_bound(), which the tests re-derive.
NOISE2_BOUND = 1.5111707644758272
MAX_OCTAVES = 16
_CL = "noise.cl"


# -- device-side tables, built once per device ---------------------------------------------
_tables: "weakref.WeakKeyDictionary[Device, dict]" = weakref.WeakKeyDictionary()


def _const_buffer(dev: Device, arr: np.ndarray) -> "cl.Buffer":
    return cl.Buffer(dev.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                     hostbuf=np.ascontiguousarray(arr))


def _cached(dev: Device, key, make) -> "cl.Buffer":
    per_dev = _tables.setdefault(dev, {})
    buf = per_dev.get(key)
    if buf is None:
        buf = per_dev[key] = _const_buffer(dev, make())
    return buf


def _perm_buffer(dev: Device, seed: int) -> "cl.Buffer":
    """The permutation for ``seed`` stored twice (512 ints), for __constant memory."""
    return _cached(dev, ("perm", int(seed)), lambda: np.tile(permutation(seed), 2).astype(np.int32))


def _kernel(dev: Device, name: str) -> "cl.Kernel":
    return dev.kernel(_CL, name, noise_defines() + (" -DGFX_FP64" if dev.info.fp64 else ""))


# -- improved noise at arbitrary points -----------------------------------------------------
def _resolve_precision(precision: str, dev: Device) -> str:
    if precision not in ("auto", "double", "float"):
        raise UsageError(f"precision must be 'auto', 'double' or 'float', not {precision!r}")
    if precision == "auto":
        return "double" if dev.info.fp64 else "float"
    if precision == "double" and not dev.info.fp64:
        raise UsageError(f"{dev.info.label} has no fp64; use precision='float' (error < 2e-6)")
    return precision


IMPROVED_LIMIT = 2.0**62  # |coordinate| below which the double lattice split is exact
_SPLIT_BLOCK = 1 << 16  # elements per block: the temporaries stay in cache


def split_coords(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> list[np.ndarray]:
    """Split float64 coordinates for the float32 kernel: the fractions x - floor(x), ...
    as float32 arrays and the lattice cells X | Y << 8 | Z << 16 (each floor mod 256, the
    period) as uint32. The split is exact in double; only the fraction is rounded to
    float32 (< 2^-25), wherever the point is. Runs in cache-sized blocks on a thread per
    core (numpy releases the GIL), since it costs more than the kernel."""
    n = x.size
    fracs = [np.empty(n, np.float32) for _ in range(3)]
    cells = np.empty(n, np.uint32)

    def block(start: int) -> None:
        sl = slice(start, min(start + _SPLIT_BLOCK, n))
        acc = np.zeros(sl.stop - sl.start, np.int64)
        for axis, c in enumerate((x, y, z)):
            f = np.floor(c[sl])
            fracs[axis][sl] = c[sl] - f
            acc |= (f.astype(np.int64) & (PERIOD - 1)) << (8 * axis)
        cells[sl] = acc

    starts = range(0, n, _SPLIT_BLOCK)
    if len(starts) > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=min(len(starts), os.cpu_count() or 1)) as pool:
            list(pool.map(block, starts))
    elif n:
        block(0)
    return fracs + [cells]


def _run_points(dev: Device, name: str, inputs: Sequence[np.ndarray], out_dtype, n: int,
                perm_seed: int = 0, extra: tuple = ()) -> np.ndarray:
    """Run a point kernel (inputs..., out, perm, extra..., n, chunk) over n points."""
    ins = [DeviceImage.from_numpy(np.ascontiguousarray(a).reshape(1, -1), dev) for a in inputs]
    out = DeviceImage.empty((1, max(n, 1)), out_dtype, dev, host_backed=True)
    if n:
        gsz, lsz, chunk = chunk_grid(n, dev)
        dev.launch(_kernel(dev, name), gsz, lsz, *[i.buffer for i in ins], out.buffer,
                   _perm_buffer(dev, perm_seed), *extra, np.int32(n), np.int32(chunk),
                   label=name)
    return out.to_numpy().reshape(-1)[:n]


def improved_noise(x, y, z, precision: str = "auto", device: Device | None = None):
    """Ken Perlin's improved noise (2002) in 3D, with his permutation table.

    Parameters
    ----------
    x, y, z
        Coordinates (scalars or arrays, broadcast together), finite, |value| < 2**62.
    precision
        ``"double"``: fp64 kernel, bit-identical to Perlin's double-precision reference
        (needs a device with fp64); ``"float"``: float32 kernel on coordinates split on the
        host in double into lattice cell (mod 256) and fraction, error < 2e-6 against the
        double result at any coordinate; ``"auto"`` (default): double where the device has
        fp64, else float.
    device
        OpenCL device (the default device when omitted).

    Returns
    -------
    float or numpy.ndarray
        Noise in about [-1, 1], of the broadcast shape: float64 (double) or float32
        (float); a Python float when every input is a scalar.

    Examples
    --------
    >>> improved_noise(3.14, 42, 7)        # his published value
    0.13691995878400012
    """
    dev = device or get_device()
    prec = _resolve_precision(precision, dev)
    scalar = all(np.ndim(a) == 0 for a in (x, y, z))
    bx, by, bz = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (x, y, z)))
    shape = bx.shape
    xs, ys, zs = (a.reshape(-1) for a in (bx, by, bz))
    n = xs.size
    # min/max propagate NaN and reach any inf: two fast reductions instead of a mask
    if n and not all(-IMPROVED_LIMIT < a.min() and a.max() < IMPROVED_LIMIT for a in (xs, ys, zs)):
        raise UsageError("improved_noise coordinates must be finite with |value| < 2**62 "
                         "(the lattice split is exact only there)")
    if n == 0:
        out = np.empty(0, np.float64 if prec == "double" else np.float32)
    elif prec == "double":
        out = _run_points(dev, "improved3_d", (xs, ys, zs), np.float64, n)
    else:
        out = _run_points(dev, "improved3_f", split_coords(xs, ys, zs), np.float32, n)
    out = out.reshape(shape)
    return float(out) if scalar else out


def improved_noise_float_raw(x, y, z, device: Device | None = None) -> np.ndarray:
    """float32 improved noise on plain float32 coordinates split inside the kernel: the
    naive port, for measuring how float32 loses the fraction far from the origin."""
    dev = device or get_device()
    xs, ys, zs = (np.ascontiguousarray(a, dtype=np.float32).reshape(-1)
                  for a in np.broadcast_arrays(x, y, z))
    return _run_points(dev, "improved3_f_raw", (xs, ys, zs), np.float32, xs.size).reshape(np.shape(xs))


# -- 2D noise images ------------------------------------------------------------------------
def _check_shape(shape) -> tuple[int, int]:
    try:
        h, w = (int(s) for s in shape)
    except (TypeError, ValueError):
        raise UsageError(f"shape must be (height, width), got {shape!r}") from None
    if h <= 0 or w <= 0:
        raise UsageError(f"shape must be positive, got {shape!r}")
    return h, w


def _check_params(scale: float, octaves: int, lacunarity: float, gain: float) -> None:
    for name, v in (("scale (pixels per lattice cell)", scale), ("lacunarity", lacunarity),
                    ("gain", gain)):
        try:
            ok = math.isfinite(float(v)) and float(v) > 0
        except (TypeError, ValueError, OverflowError):
            ok = False
        if not ok:
            raise UsageError(f"{name} must be a finite number > 0, got {v!r}")
    if not isinstance(octaves, (int, np.integer)) or not 1 <= int(octaves) <= MAX_OCTAVES:
        raise UsageError(f"octaves must be a whole number 1..{MAX_OCTAVES}, got {octaves!r}")


# float32 coordinates hold no fraction beyond this (pixel centres and lattice points alike)
MAX_COORD = float(2**24)


def _check_plan(shape, plan: list, offset) -> tuple[float, float]:
    """The offset as floats; UsageError when it, or a lattice coordinate some octave of the
    plan reaches, is not finite or lies beyond float32's whole-number range."""
    try:
        ox, oy = (float(v) for v in offset)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"offset must be (x, y) numbers, got {offset!r}") from None
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise UsageError(f"offset must be finite, got ({ox}, {oy})")
    extent = max(abs(ox), abs(oy)) + max(shape) + 1.0
    if extent >= MAX_COORD:
        raise UsageError(f"offset ({ox:g}, {oy:g}) is too far out: pixel coordinates must stay "
                         f"below 2^24 (float32); tile nearer the origin")
    for fx, fy, amp, _, _ in plan:
        top = max(fx, fy) * extent
        if not (math.isfinite(top) and math.isfinite(amp)) or top >= MAX_COORD:
            raise UsageError("the finest octave reaches lattice coordinates beyond 2^24 (float32 "
                             "keeps no fraction there): use a larger scale, fewer octaves or a "
                             "smaller lacunarity or offset")
    return ox, oy


def _row_grid(h: int, w: int, dev: Device) -> tuple[tuple[int], tuple[int], int]:
    """Work for the image kernels: each work-item one run of ``seg`` pixels of a row (CPU:
    long runs that vectorise), or one pixel (GPU)."""
    if dev.is_cpu:
        seg, local = min(w, 2048), 4
    else:
        seg, local = 1, 64
    return (h * -(-w // seg),), (local,), seg


# Below this many pixels per lattice cell the cell-by-cell walk costs more than gathering
# a block's column coefficients first (docs/pocl.md, "Noise and cellular"). Both kernels
# give the same value per pixel.
RUN_MIN_PIXELS = 12.0


def _walk(prefix: str, freq: float) -> str:
    return f"{prefix}_cells" if freq * RUN_MIN_PIXELS <= 1.0 else f"{prefix}_blocks"


def _noise2_image(dev: Device, shape, perm_buf, table_buf, plan: list, offset,
                  to_device: bool):
    """Run one launch per octave of the plan (``octaves_plan`` rows)."""
    h, w = shape
    out = DeviceImage.empty((h, w), np.float32, dev, host_backed=not to_device)
    gsz, lsz, seg = _row_grid(h, w, dev)
    for o, (fx, fy, amp, px, py) in enumerate(plan):
        name = _walk("noise2", fx)
        pl = np.array([fx, fy, amp / NOISE2_BOUND, 0.0], np.float32).view(cl.cltypes.float4)[0]
        per = np.array([px, py], np.int32).view(cl.cltypes.int2)[0]
        dev.launch(_kernel(dev, name), gsz, lsz, out.buffer, np.int32(w), np.int32(h),
                   np.int32(seg), perm_buf, table_buf, pl, per, np.int32(o),
                   np.float32(offset[0]), np.float32(offset[1]), label=name)
    return out if to_device else out.to_numpy()


@register("perlin", inputs=())
def perlin(
    shape: tuple[int, int],
    scale: float,
    octaves: int = 1,
    lacunarity: float = 2.0,
    gain: float = 0.5,
    seed: int = 0,
    tileable: bool = False,
    offset: tuple[float, float] = (0.0, 0.0),
    to_device: bool = False,
    device: Device | None = None,
):
    """2D gradient noise (fBm), the "Moving Noise" gradient set, in [-1, 1].

    Parameters
    ----------
    shape
        ``(height, width)`` in pixels.
    scale
        Pixels per lattice cell of the first octave (the noise's feature size).
    octaves, lacunarity, gain
        fBm: octave ``o`` has frequency ``lacunarity**o / scale`` and weight
        ``gain**o``; the weights are normalised to sum to 1, so the result stays in
        [-1, 1].
    seed
        Picks the permutation: 0 is Perlin's table, other seeds a seeded shuffle of it.
    tileable
        Make the image wrap: each octave's lattice period is a whole number of cells
        across the image, ``round(W / scale * lacunarity**o)`` by
        ``round(H / scale * lacunarity**o)`` (at least 1), its frequency adjusted to fit,
        so the period equals the image. Column W continues column 0 to float rounding.
    offset
        ``(x, y)`` pixel offset of the image origin, so tiles of a larger texture join.
    to_device
        Return a :class:`DeviceImage` instead of numpy (no host round trip).
    device
        OpenCL device (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32 ``H x W``. Pixel (j, i) samples the lattice point
        ``((i + 0.5 + offset_x) * f, (j + 0.5 + offset_y) * f)``.
    """
    shape = _check_shape(shape)
    _check_params(scale, octaves, lacunarity, gain)
    dev = device or get_device()
    plan = octaves_plan(shape, float(scale), int(octaves), float(lacunarity), float(gain),
                        tileable)
    offset = _check_plan(shape, plan, offset)
    table = _cached(dev, ("static_table",), lambda: static_table().astype(np.uint32))
    return _noise2_image(dev, shape, _perm_buffer(dev, seed), table, plan, offset, to_device)


def improved_noise_slice(shape: tuple[int, int], scale: float, z: float,
                         offset: tuple[float, float] = (0.0, 0.0), to_device: bool = False,
                         device: Device | None = None):
    """One image of Perlin's 3D improved noise (float32) at lattice depth ``z``.

    The classic way of animating 2D noise, by slicing a higher dimension with ``z`` as
    time (the baseline :class:`DynamicNoise` is measured against).

    Parameters
    ----------
    shape
        ``(height, width)`` in pixels.
    scale
        Pixels per lattice cell.
    z
        Depth of the slice in lattice units; split into cell and fraction on the host in
        double, so any z keeps float32 accuracy.
    offset
        ``(x, y)`` pixel offset of the image origin.
    to_device
        Return a :class:`DeviceImage` instead of numpy.
    device
        OpenCL device (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32 ``H x W``: pixel (j, i) is Perlin's noise at
        ``((i + 0.5 + ox) / scale, (j + 0.5 + oy) / scale, z)`` (unnormalised, in about
        [-1, 1]), within 2e-6 of his double-precision values.
    """
    h, w = _check_shape(shape)
    _check_params(scale, 1, 1.0, 1.0)
    offset = _check_plan((h, w), [(1.0 / scale, 1.0 / scale, 1.0, 0, 0)], offset)
    if not (math.isfinite(float(z)) and abs(float(z)) < 2.0**62):
        raise UsageError(f"z must be finite and |z| < 2**62, got {z!r}")
    dev = device or get_device()
    fz = float(np.floor(z))
    out = DeviceImage.empty((h, w), np.float32, dev, host_backed=not to_device)
    gsz, lsz, seg = _row_grid(h, w, dev)
    f = np.float32(1.0 / scale)
    name = _walk("slice3", float(f))
    dev.launch(_kernel(dev, name), gsz, lsz, out.buffer, np.int32(w), np.int32(h),
               np.int32(seg), _perm_buffer(dev, 0), f, f, np.float32(offset[0]),
               np.float32(offset[1]), np.int32(int(fz) & (PERIOD - 1)), np.float32(z - fz),
               label=name)
    return out if to_device else out.to_numpy()


# -- dynamic ("moving") noise ---------------------------------------------------------------
class TableState(NamedTuple):
    """Fields of the 256 gradient-table entries (each uint8 arrays of 256)."""

    scale: np.ndarray  # 0..7, the gradient's length in sevenths
    down: np.ndarray  # 1 when the scale is walking down (-1), 0 when up (+1)
    direction: np.ndarray  # 0..7, index into {(1,2), (1,-2), (-1,2), ..., (-2,-1)}


class DynamicNoise:
    """Moving noise (Dan Nielsen, "Moving Noise", gamedev.net 2009).

    2D noise whose gradient table changes in time steps: per step each entry's 3-bit
    scale moves one unit (on a coin toss) along its walk 0..7..0, and while an entry's
    scale is 0 its gradient direction is re-chosen, which cannot show. The coin tosses
    are a counter-based hash of (seed, step, entry), so frames are reproducible and do
    not depend on work-group sizes; the permutation is a separate, fixed table.

    Parameters
    ----------
    shape, scale, octaves, lacunarity, gain, tileable, offset
        As for :func:`perlin`.
    seed
        Seeds the permutation, the initial table and every coin toss.
    device
        OpenCL device (the default device when omitted).

    Examples
    --------
    >>> dn = DynamicNoise((256, 256), 32, seed=1)
    >>> frame0 = dn.image()
    >>> frame1 = dn.step().image()
    """

    def __init__(self, shape: tuple[int, int], scale: float, seed: int = 0, octaves: int = 1,
                 lacunarity: float = 2.0, gain: float = 0.5, tileable: bool = False,
                 offset: tuple[float, float] = (0.0, 0.0), device: Device | None = None):
        self.shape = _check_shape(shape)
        _check_params(scale, octaves, lacunarity, gain)
        self.device = device or get_device()
        self.seed = int(seed)
        self._plan = octaves_plan(self.shape, float(scale), int(octaves), float(lacunarity),
                                  float(gain), tileable)
        self.offset = _check_plan(self.shape, self._plan, offset)
        self._perm = _perm_buffer(self.device, self.seed)
        # the article's byte per entry, held in a 32-bit word (see noise.cl)
        self._table = cl.Buffer(self.device.context, cl.mem_flags.READ_WRITE, 256 * 4)
        self.time = 0
        self.device.launch(_kernel(self.device, "dyn_init"), (256,), (64,), self._table,
                           np.uint32(self.seed & 0xFFFFFFFF), label="dyn_init")

    def step(self, n: int = 1) -> "DynamicNoise":
        """Advance ``n`` time steps (one kernel launch) and return self."""
        n = int(n)
        if n < 0:
            raise UsageError(f"dynamic noise steps forward only; got n={n}")
        if n:
            self.device.launch(_kernel(self.device, "dyn_step"), (256,), (64,), self._table,
                               np.uint32(self.seed & 0xFFFFFFFF), np.uint32(self.time),
                               np.int32(n), label="dyn_step")
            self.time += n
        return self

    def image(self, to_device: bool = False):
        """The current frame: float32 ``H x W`` in [-1, 1] (numpy, or a DeviceImage)."""
        return _noise2_image(self.device, self.shape, self._perm, self._table, self._plan,
                             self.offset, to_device)

    def sample(self, x, y) -> np.ndarray:
        """The current noise (one octave, the table as it is now) at arbitrary lattice
        points: float32 of the broadcast shape, in [-1, 1]. Point by point, the form in
        which the article counts its cost against 3D noise (4 corners instead of 8).
        Coordinates are rounded to float32, so keep them within a few thousand units."""
        bx, by = np.broadcast_arrays(np.asarray(x, np.float32), np.asarray(y, np.float32))
        if bx.size == 0:
            return np.empty(bx.shape, np.float32)
        out = _run_points(self.device, "noise2_points", (bx.ravel(), by.ravel()), np.float32,
                          bx.size, self.seed, (self._table, np.float32(1.0 / NOISE2_BOUND)))
        return out.reshape(bx.shape)

    @property
    def frame(self) -> np.ndarray:
        """The current frame as numpy (same as :meth:`image`)."""
        return self.image()

    @property
    def table(self) -> np.ndarray:
        """The 256 gradient-table bytes: bits 0-2 direction, bit 3 walking down, 4-6 scale."""
        out = np.empty(256, np.uint32)
        cl.enqueue_copy(self.device.queue, out, self._table)
        return out.astype(np.uint8)

    @table.setter
    def table(self, values: np.ndarray) -> None:
        values = np.ascontiguousarray(values, dtype=np.uint8)
        if values.shape != (256,):
            raise UsageError(f"the gradient table has 256 entries, got shape {values.shape}")
        cl.enqueue_copy(self.device.queue, self._table, values.astype(np.uint32))
        self.device.finish()

    @property
    def state(self) -> TableState:
        """The table split into its fields (scale, down, direction)."""
        return TableState(*table_fields(self.table))


@register("dynamic_noise", inputs=())
def dynamic_noise(
    shape: tuple[int, int],
    scale: float,
    frame: int = 0,
    seed: int = 0,
    octaves: int = 1,
    lacunarity: float = 2.0,
    gain: float = 0.5,
    tileable: bool = False,
    offset: tuple[float, float] = (0.0, 0.0),
    to_device: bool = False,
    device: Device | None = None,
):
    """Frame ``frame`` of :class:`DynamicNoise` (that many steps from the initial table).

    Parameters are those of :class:`DynamicNoise`; ``to_device`` returns a DeviceImage.
    Each call replays the steps (256 entries per step: microseconds each); a frame loop
    should keep one DynamicNoise and call ``step()``.
    """
    dn = DynamicNoise(shape, scale, seed, octaves, lacunarity, gain, tileable, offset, device)
    return dn.step(frame).image(to_device)
