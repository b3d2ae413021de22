"""Cellular (Worley) textures after "Cellular Textures, the light speed approach".

One jittered feature point per grid cell, derived from a hash of the cell index and the
seed (nothing is stored), nearest-point search over neighbouring cells, tileable by
wrapping cell indices. Features F1, F2, F2-F1, F1+F2, F1*F2, F1/F2 and the nearest cell's
random value ("cell"); metrics euclidean, manhattan, chebyshev; 2D textures and points, and
3D points (:func:`cellular3_at`, :func:`cellular_volume`), exact at full jitter.

Search modes
------------
``3x3``
    The article's light-speed search: the sample's cell and its 8 neighbours. Exact only
    for small jitter (below).
``5x5``
    The article's fix: 25 cells.
``brute``
    Every feature point of the domain (plus a 3-cell margin, for samples near the
    border of a non-tileable texture and for periodic copies): the O(n m) baseline.
``exact`` (default)
    The 3x3 search, then only those ring cells (ring 2, 3, ...) whose square lies closer
    than the current F2 (F1 for ``feature="f1"``). Exact at every jitter <= 1.

Points and jitter
-----------------
The point of cell c is ``c + o(c)`` with ``o = 0.5 + jitter * (u - 0.5)``, ``u`` in
[0, 1) per axis from a 32-bit hash: a point uniformly placed in the square of half-width
``h = jitter / 2`` around its cell centre.

What is provable about the 3x3 search
-------------------------------------
A sample s lies in cell (0, 0). Each cell's point may sit anywhere in its own box,
independently of the others, so 3x3 is exact for every configuration iff, for every s,
the k-th smallest (k = 1 for F1, 2 for F2) of the *farthest* box distances of the 9
inner cells is at most the *nearest* box distance of every ring-2 cell (ring 3 and
beyond are farther still). This worst case is attainable, so the resulting jitter is the
exact threshold, computed by :func:`gpgpu_fx.reference.cellular.critical_jitter`.
The thresholds (tested: 3x3 equals brute force just below them on samples near cell
corners, and the benchmark charts the mismatch rate climbing above them):

* euclidean, F1 and F2: 2/3, i.e. points within +-1/3 of the centre per axis. The worst
  sample is a cell corner, s = (1, 1): the own point is at most sqrt(2) (1/2 + h) away,
  and so is the point of the side neighbour (1, 0) (which settles F2 too), while a point
  of ring cell (2, 0) can be as near as sqrt((3/2 - h)^2 + (1/2 - h)^2); equal at h = 1/3.
* manhattan, F1 and F2: 1/2 (+-1/4 per axis).
* chebyshev, F1 and F2: 1, i.e. 3x3 is exact at every jitter. F1: the own point is
  within 1/2 + h <= 1 on both axes, a ring-2 point more than 3/2 - h >= 1 away on one.
  F2 at full jitter is exact only through ties (e.g. s at the centre: side neighbour and
  ring-2 point both at 1.5), which rounding keeps: the distance arithmetic is monotone.
* The article's disk form, euclidean: points within a disk of radius rho of their
  centres (FastNoise Lite's rho = 0.437): at the corner sample the own point and three
  neighbours are at most sqrt(0.5) + rho away, ring cell (2, 1)'s at least
  sqrt(2.5) - rho, so 3x3 is exact for F1 and F2 iff rho <= (sqrt(2.5) - sqrt(0.5)) / 2
  = 0.4370 (the corner is the worst sample: :func:`~gpgpu_fx.reference.cellular.
  disk_margin`). A square jitter box fits that disk only for jitter <= 0.618, so the box
  threshold 2/3 is the sharper statement for this generator.
* The 5x5 search is exact at full jitter for F1 (all metrics) and for F2 with the
  euclidean and chebyshev metrics: F2 is below the distance to the farther of the own
  point and the neighbour on the sample's side, < 1.81 (euclidean), 1.5 (chebyshev),
  2.5 (manhattan), and a ring-r point is more than r - 1 away; manhattan F2 can need
  ring 3. The same bounds cap the exact search at ring 3 and justify brute force's
  3-cell margin.
"""

from __future__ import annotations

from typing import Literal, Sequence

import numpy as np

from .._noise_tables import (CELLULAR_FEATURES, CELLULAR_METRICS, cell_offsets, cells_pair,
                             cells_triple, cellular_defines,
                             check_jitter, hash32, offset_range, seed_hash)
from ..errors import UsageError
from ..image import DeviceImage
from ..registry import register
from ..runtime import Device, chunk_grid, get_device
from .bounds import reduce_buffer

Feature = Literal["f1", "f2", "f2-f1", "f1+f2", "f1*f2", "f1/f2", "cell"]
Metric = Literal["euclidean", "manhattan", "chebyshev"]
Search = Literal["exact", "3x3", "5x5", "brute"]
FEATURES = {f: i for i, f in enumerate(CELLULAR_FEATURES)}
METRICS = {m: i for i, m in enumerate(CELLULAR_METRICS)}
SEARCHES = {"3x3": 0, "5x5": 1, "brute": 2, "exact": 3}

_cells = cells_pair
_jitter = check_jitter


def cellular_points(cells, jitter: float = 1.0, seed: int = 0) -> np.ndarray:
    """The feature points of a cellular texture, in cell units.

    Parameters
    ----------
    cells
        ``int`` or ``(cells_x, cells_y)``.
    jitter, seed
        As for :func:`cellular`.

    Returns
    -------
    numpy.ndarray
        ``(cells_y * cells_x) x 2`` float64 (x, y), row-major by cell (``c_y * cells_x +
        c_x``). Each is ``c + o`` with ``o`` the kernel's float32 offset, held exactly.
        For a tileable texture the points repeat with period (cells_x, cells_y).
    """
    cx, cy = _cells(cells)
    if cx * cy > 2**26:
        raise UsageError(f"cellular_points returns one point per cell: at most 2^26 cells, got "
                         f"{cx} x {cy}")
    o = cell_offsets((cx, cy), jitter, seed).astype(np.float64)
    iy, ix = np.divmod(np.arange(cx * cy, dtype=np.int64), cx)
    return np.stack([ix + o[:, 0], iy + o[:, 1]], axis=-1)


def _options(feature: str, metric: str, search: str, tileable: bool) -> str:
    for val, table, what in ((feature, FEATURES, "feature"), (metric, METRICS, "metric"),
                             (search, SEARCHES, "search")):
        if val not in table:
            raise UsageError(f"unknown cellular {what} {val!r}; choose one of {', '.join(table)}")
    # correctly rounded sqrt/divide (already so on CPUs) keep other devices bit-exact
    # with the numpy reference; the F2 features share one build (the kernels' fsel)
    search_class = 0 if feature == "f1" else 6 if feature == "cell" else 1
    return (f"-DFEATURE={search_class} -DMETRIC={METRICS[metric]} "
            f"-DSEARCH={SEARCHES[search]} -DTILE={int(bool(tileable))} {cellular_defines()} "
            "-cl-fp32-correctly-rounded-divide-sqrt")


# the CellParams record of clkernels/cellular.cl, field for field
CELL_FIELDS = np.dtype([("ncx", "<i4"), ("ncy", "<i4"), ("ncz", "<i4"), ("seedh", "<u4"),
                        ("jit", "<f4"), ("omin", "<f4"), ("omax", "<f4"), ("fsel", "<i4")])


class _Setup:
    """What the evaluation kernels take: validated parameters as kernel arguments, the
    build options, and a pass-2 scratch buffer (one float per sample, exact search only).
    ``params`` is the kernels' CellParams record (cells per axis, a third axis of 1 in 2D)."""

    def __init__(self, cells, feature, metric, jitter, search, tileable, seed, device, n,
                 dims: int = 2):
        self.cells = _cells(cells) if dims == 2 else cells_triple(cells)
        self.opts = _options(feature, metric, search, tileable)
        self.dev = device or get_device()
        omin, omax = offset_range(jitter)
        ncx, ncy, ncz = self.cells + (1,) * (3 - dims)
        self.params = np.array((ncx, ncy, ncz, seed_hash(seed), _jitter(jitter), omin, omax,
                                FEATURES[feature]), CELL_FIELDS)[()]
        self.scratch_bytes = 4 * n if search == "exact" else 4
        self.scratch = self.dev.alloc(self.scratch_bytes)

    def kernel(self, name: str):
        return self.dev.kernel("cellular.cl", name, self.opts)

    def done(self) -> None:
        """Give the scratch buffer back (the in-order queue finishes with it first)."""
        self.dev.release(self.scratch, self.scratch_bytes)


def _shape(shape) -> tuple[int, int]:
    if isinstance(shape, (int, np.integer)):
        shape = (int(shape), int(shape))
    try:
        h, w = (int(s) for s in shape)
    except (TypeError, ValueError):
        raise UsageError(f"shape must be (height, width), got {shape!r}") from None
    if h < 1 or w < 1:
        raise UsageError(f"shape must be positive, got ({h}, {w})")
    if h * w >= 2**31:
        raise UsageError(f"at most 2^31 - 1 pixels per texture, got {h} x {w}")
    return h, w


def _grid_layout(w: int, h: int, dev: Device) -> tuple[tuple, tuple, int]:
    """(global, local, chunk) for the grid kernel: a work-item per row segment on CPUs
    (long contiguous runs vectorise), a pixel per work-item elsewhere."""
    if not dev.is_cpu:
        return (w, h), (64, 1), 1
    segs = max(1, -(-w // 2048))
    while segs * h < 64 and -(-w // (segs * 2)) >= 64:  # small textures: keep both cores busy
        segs *= 2
    chunk = -(-w // segs)
    return (segs, h), (1, 4), chunk


@register("cellular", inputs=())
def cellular(
    shape: Sequence[int],
    cells: int | Sequence[int] = 8,
    feature: Feature = "f1",
    metric: Metric = "euclidean",
    jitter: float = 1.0,
    search: Search = "exact",
    tileable: bool = True,
    seed: int = 0,
    normalize: bool = True,
    to_device: bool = False,
    device: Device | None = None,
):
    """Render a cellular (Worley) texture.

    Parameters
    ----------
    shape
        ``(height, width)`` of the texture (an int gives a square).
    cells
        Grid cells across the texture: ``int`` or ``(cells_x, cells_y)``. Pixel (row j,
        column i) samples the point ((i + 0.5) cells_x / W, (j + 0.5) cells_y / H) in
        cell units.
    feature
        ``"f1"`` (distance to the nearest point), ``"f2"`` (second nearest) or
        ``"f2-f1"`` (the article's "distance of the two closest points"), ``"f1+f2"``,
        ``"f1*f2"``, ``"f1/f2"``, or ``"cell"`` (a random value in [-1, 1) per cell, of the
        nearest point's cell: flat-shaded Voronoi cells).
    metric
        ``"euclidean"``, ``"manhattan"`` or ``"chebyshev"``.
    jitter
        How far points stray from their cell centres, in [0, 1] of a cell (0: a regular
        grid; 1: anywhere in the cell).
    search
        ``"exact"`` (default), ``"3x3"``, ``"5x5"`` or ``"brute"`` (see the module notes:
        3x3 is exact only for small jitter).
    tileable
        Wrap cell indices so the texture tiles seamlessly with period ``cells``.
    seed
        Any integer (taken modulo 2^32); same seed, same texture, bit for bit.
    normalize
        True: rescale to 0..1 with the min/max bounds reduction (the article's
        normalise step). False: raw distances in cell units.
    to_device
        Return a :class:`DeviceImage` (no host copy) instead of numpy.
    device
        Device to render on (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        ``H x W`` float32.
    """
    h, w = _shape(shape)
    st = _Setup(cells, feature, metric, jitter, search, tileable, seed, device, h * w)
    dev = st.dev
    out = DeviceImage.empty((h, w), np.float32, dev, host_backed=not to_device)
    gsz, lsz, chunk = _grid_layout(w, h, dev)
    sx, sy = np.float32(st.cells[0] / w), np.float32(st.cells[1] / h)
    # sliced by rows so Ctrl-C stops a long (brute) search within about a slice
    work = h * w * (st.cells[0] * st.cells[1] if search == "brute" else 25)
    dev.launch_sliced(st.kernel("cellular_grid"), gsz, lsz, out.buffer, st.scratch, np.int32(w),
                      np.int32(h), np.int32(chunk), sx, sy, st.params, work=work,
                      label=f"cellular {search}")
    st.done()
    if normalize:
        red = reduce_buffer(out.buffer, h * w, 1, np.float32, dev, count_nan=False)
        g, l, ch = chunk_grid(h * w, dev)
        kn = st.kernel("cellular_normalize")
        dev.launch(kn, g, l, out.buffer, red.lo, red.hi, np.int32(h * w), np.int32(ch),
                   label="cellular normalize")
        red.release()
    return out if to_device else out.to_numpy()


def _samples(samples, dim: int) -> np.ndarray:
    """``samples`` as a float32 N x dim array; UsageError for what the kernels cannot take."""
    try:
        pts = np.ascontiguousarray(samples, dtype=np.float32)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"samples must be an N x {dim} array of numbers, got "
                         f"{type(samples).__name__}") from None
    if pts.ndim != 2 or pts.shape[1] != dim:
        names = "(x, y)" if dim == 2 else "(x, y, z)"
        raise UsageError(f"samples must be an N x {dim} array of {names}, got shape {pts.shape}")
    if pts.shape[0] >= 2**31:
        raise UsageError("at most 2^31 - 1 samples per call")
    if pts.size and (not np.isfinite(pts).all() or np.abs(pts).max() >= 2**24):
        raise UsageError("samples must be finite and within +-2^24 cell units "
                         "(float32 holds no fraction beyond)")
    return pts


def cellular_at(
    samples,
    cells: int | Sequence[int] = 8,
    feature: Feature = "f1",
    metric: Metric = "euclidean",
    jitter: float = 1.0,
    search: Search = "exact",
    tileable: bool = True,
    seed: int = 0,
    device: Device | None = None,
) -> np.ndarray:
    """Evaluate the cellular feature at arbitrary points (raw distance, cell units).

    Parameters
    ----------
    samples
        ``N x 2`` array of (x, y) positions in cell units (converted to float32). With
        ``tileable`` any position works and wraps with period ``cells``; otherwise cell
        indices are unbounded (the texture extends past its border).
    cells, feature, metric, jitter, search, tileable, seed
        As for :func:`cellular`.

    Returns
    -------
    numpy.ndarray
        ``N`` float32 distances; the grid texture with ``normalize=False`` equals this at
        its pixel centres, bit for bit.
    """
    return _points_eval(samples, 2, cells, feature, metric, jitter, search, tileable, seed,
                        device)


def _points_eval(samples, dims: int, cells, feature, metric, jitter, search, tileable, seed,
                 device) -> np.ndarray:
    """The 2D or 3D point kernel over ``samples`` (N x dims)."""
    pts = _samples(samples, dims)
    n = pts.shape[0]
    if n == 0:
        return np.empty(0, np.float32)
    st = _Setup(cells, feature, metric, jitter, search, tileable, seed, device, n, dims)
    src = DeviceImage.from_numpy(pts, st.dev)
    out = DeviceImage.empty((n, 1), np.float32, st.dev, host_backed=True)
    g, l, chunk = chunk_grid(n, st.dev)
    name = "cellular_points_eval" if dims == 2 else "cellular3_points_eval"
    st.dev.launch(st.kernel(name), g, l, src.buffer, out.buffer, st.scratch, np.int32(n),
                  np.int32(chunk), st.params, label=f"{name} {search}")
    st.done()
    return out.to_numpy()[:, 0]


def device_offsets(cells, jitter: float = 1.0, seed: int = 0,
                   device: Device | None = None) -> np.ndarray:
    """The kernel's own feature-point offsets (float32, like :func:`cell_offsets`), read
    back from the device: lets tests check the host hash against the kernel's."""
    cx, cy = _cells(cells)
    dev = device or get_device()
    out = DeviceImage.empty((cx * cy, 2), np.float32, dev, host_backed=True)
    k = dev.kernel("cellular.cl", "cellular_offsets", _options("f1", "euclidean", "3x3", True))
    dev.launch(k, (cx, cy), (1, 1) if dev.is_cpu else (16, 4), out.buffer, np.int32(cx),
               np.int32(cy), seed_hash(seed), _jitter(jitter))
    return out.to_numpy()


def cellular3_at(
    samples,
    cells: int | Sequence[int] = 4,
    feature: Feature = "f1",
    metric: Metric = "euclidean",
    jitter: float = 1.0,
    search: Search = "exact",
    tileable: bool = True,
    seed: int = 0,
    device: Device | None = None,
) -> np.ndarray:
    """3D cellular feature at arbitrary points (raw distance in cell units, or cell value).

    Parameters
    ----------
    samples
        ``N x 3`` array of (x, y, z) positions in cell units (converted to float32).
    cells
        ``int`` or ``(cells_x, cells_y, cells_z)``: the period when ``tileable``.
    feature, metric, jitter, search, tileable, seed
        As for :func:`cellular`; ``exact`` searches the 3 x 3 x 3 box, then only those
        shells (r = 2, 3, ...) whose cells can hold a closer point, so it equals ``brute``
        at every jitter.

    Returns
    -------
    numpy.ndarray
        ``N`` float32 values.
    """
    return _points_eval(samples, 3, cells, feature, metric, jitter, search, tileable, seed,
                        device)


def cellular_volume(shape: Sequence[int], cells: int | Sequence[int] = 4, **kwargs) -> np.ndarray:
    """A ``D x H x W`` float32 volume of 3D cellular (voxel centres, raw values).

    Voxel (k, j, i) samples ((i + 0.5) cx / W, (j + 0.5) cy / H, (k + 0.5) cz / D) in cell
    units; ``kwargs`` are those of :func:`cellular3_at`.
    """
    try:
        d, h, w = (int(v) for v in shape)
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"shape must be (depth, height, width), got {shape!r}") from None
    if min(d, h, w) < 1 or d * h * w >= 2**31:
        raise UsageError(f"volume shape must be positive and under 2^31 voxels, got {shape!r}")
    cx, cy, cz = cells_triple(cells)
    axes = [(np.arange(m, dtype=np.float32) + np.float32(0.5)) * np.float32(c / m)
            for m, c in ((w, cx), (h, cy), (d, cz))]
    Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=-1)
    return cellular3_at(pts, (cx, cy, cz), **kwargs).reshape(d, h, w)
