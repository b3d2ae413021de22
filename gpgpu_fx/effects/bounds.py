"""Axis-aligned bounds of point sets and per-channel min/max of images, as a two-stage
OpenCL reduction (after "Computation of Bounding Primitives on the GPU").

NaN policy (both functions): NaN values are ignored and counted per component; pass
``return_nan_count=True`` to get the counts as a third result. A component that holds
only NaNs gets NaN bounds. ``+inf``/``-inf`` are ordinary values and pass through. A zero
bound comes back as ``+0.0`` even when the data held ``-0.0`` (they compare equal; one
canonical zero keeps results bit-identical whatever the work-group size). Empty input is
a :class:`~gpgpu_fx.errors.UsageError`.
"""

from __future__ import annotations

import os

from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..image import DeviceImage
from ..runtime import Device, cl, get_device

# dtype -> (build options, accumulator dtype)
_TYPES = {
    np.dtype(np.float32): ("-DTYPE=float -DTYPE_FLOAT=1", np.float32),
    np.dtype(np.float16): ("-DTYPE=half -DTYPE_HALF=1", np.float32),
    np.dtype(np.uint8): ("-DTYPE=uchar -DLIMIT_MAX=UCHAR_MAX -DLIMIT_MIN=0", np.uint8),
    np.dtype(np.int8): ("-DTYPE=char -DLIMIT_MAX=CHAR_MAX -DLIMIT_MIN=CHAR_MIN", np.int8),
    np.dtype(np.uint16): ("-DTYPE=ushort -DLIMIT_MAX=USHRT_MAX -DLIMIT_MIN=0", np.uint16),
    np.dtype(np.int16): ("-DTYPE=short -DLIMIT_MAX=SHRT_MAX -DLIMIT_MIN=SHRT_MIN", np.int16),
    np.dtype(np.uint32): ("-DTYPE=uint -DLIMIT_MAX=UINT_MAX -DLIMIT_MIN=0", np.uint32),
    np.dtype(np.int32): ("-DTYPE=int -DLIMIT_MAX=INT_MAX -DLIMIT_MIN=INT_MIN", np.int32),
}
MAX_COMPONENTS = 16
_CPU_CHUNK = 8192  # rows per work-item on CPU devices (multiple of 8)


@dataclass
class Reduction:
    """Result of :func:`reduce_buffer` still on the device: ``lo``/``hi``/``nan`` buffers
    of ``d`` accumulators each (float32 for float and half data), so later kernels (the
    cellular normalise step) can read the bounds without a host round trip."""

    device: Device
    d: int
    acc_dtype: np.dtype
    lo: "cl.Buffer"
    hi: "cl.Buffer"
    nan: "cl.Buffer"

    def to_host(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lo, hi, nan_count) as numpy arrays of length ``d``."""
        q = self.device.queue
        lo = np.empty(self.d, self.acc_dtype)
        hi = np.empty(self.d, self.acc_dtype)
        nan = np.empty(self.d, np.int32)
        cl.enqueue_copy(q, lo, self.lo)
        cl.enqueue_copy(q, hi, self.hi)
        cl.enqueue_copy(q, nan, self.nan)
        return lo, hi, nan.astype(np.int64)

    def release(self) -> None:
        for buf, n in ((self.lo, self.d * 4), (self.hi, self.d * 4), (self.nan, self.d * 4)):
            self.device.release(buf, n)


def _grid(n: int, dev: Device) -> tuple[int, int, int]:
    """(work-items, local size, rows per work-item) for ``n`` rows. CPU: contiguous chunks
    (multiples of the 16-row block), at least ~16 work-groups per core for balance; GPU:
    one block of 8 rows per work-item."""
    if dev.is_cpu:
        local = 4
        chunk = _CPU_CHUNK
        while chunk > 64 and -(-n // chunk) < 16 * local:
            chunk //= 2
    else:
        local, chunk = 64, 8
    items = -(-n // chunk)
    return items, local, chunk


def reduce_buffer(buffer: "cl.Buffer", n: int, d: int, dtype, device: Device,
                  count_nan: bool = True) -> Reduction:
    """Per-component min/max/NaN count of ``n`` rows of ``d`` values of ``dtype`` in a
    device buffer (the two-stage kernel; results stay on the device). With
    ``count_nan=False`` NaNs are still skipped but not counted (the counts read 0)."""
    dtype = np.dtype(dtype)
    if dtype not in _TYPES:
        names = ", ".join(sorted(t.name for t in _TYPES))
        raise UsageError(f"min/max reduction supports {names}, not {dtype}")
    if n <= 0:
        raise UsageError("cannot compute bounds of an empty array (0 rows)")
    if not 1 <= d <= MAX_COMPONENTS:
        raise UsageError(f"bounds need 1 to {MAX_COMPONENTS} components per row, got {d}")
    if n >= 2**31:
        raise UsageError(f"at most 2^31 - 1 rows per call, got {n}")
    opts, acc = _TYPES[dtype]
    acc = np.dtype(acc)
    items, local, chunk = _grid(n, device)
    groups = -(-items // local)
    vw = 16 if device.is_cpu else 8  # 16 floats = one AVX-512 register
    opts = f"{opts} -DD={d} -DLOCAL_SIZE={local} -DVW={vw} -DCOUNT_NAN={int(bool(count_nan))}"
    k1 = device.kernel("bounds.cl", "bounds_partial", opts)
    k2 = device.kernel("bounds.cl", "bounds_final", opts)
    pbytes = groups * d * 4  # accumulators are at most 4 bytes
    p_lo, p_hi, p_nan = device.alloc(pbytes), device.alloc(pbytes), device.alloc(pbytes)
    red = Reduction(device, d, acc, device.alloc(d * 4), device.alloc(d * 4), device.alloc(d * 4))
    device.launch(k1, (items,), (local,), buffer, np.int32(n), np.int32(chunk), p_lo, p_hi, p_nan,
                  label="bounds_partial")
    device.launch(k2, (1,), (1,), p_lo, p_hi, p_nan, np.int32(groups), red.lo, red.hi, red.nan,
                  label="bounds_final")
    for b in (p_lo, p_hi, p_nan):  # the in-order queue finishes with them before reuse
        device.release(b, pbytes)
    return red


def _finish(red: Reduction, dtype: np.dtype, return_nan_count: bool):
    lo, hi, nan = red.to_host()
    red.release()
    if dtype.kind == "f":
        empty = lo > hi  # only NaNs: the accumulators never moved from (+inf, -inf)
        lo = np.where(empty, np.nan, lo)
        hi = np.where(empty, np.nan, hi)
    lo, hi = lo.astype(dtype), hi.astype(dtype)
    return (lo, hi, nan) if return_nan_count else (lo, hi)


def _rows(data, what: str, device: Device | None):
    """(DeviceImage, n rows, d) for an N x D array or DeviceImage (numpy is wrapped
    without a copy on CPU devices, see :meth:`DeviceImage.from_numpy`)."""
    if isinstance(data, DeviceImage):
        n = data.shape[0] if len(data.shape) == 2 and what == "points" else data.height * data.width
        d = data.shape[1] if what == "points" else data.channels
        return data, n, d
    arr = np.asarray(data)
    dev = device or get_device()
    if what == "points":
        if arr.ndim != 2:
            raise UsageError(f"points must be an N x D array, got shape {arr.shape}")
        n, d = arr.shape
    else:
        if arr.ndim not in (2, 3):
            raise UsageError(f"image must be H x W or H x W x C, got shape {arr.shape}")
        n = arr.shape[0] * arr.shape[1]
        d = arr.shape[2] if arr.ndim == 3 else 1
    if arr.size == 0:
        raise UsageError(f"cannot compute bounds of an empty array (shape {arr.shape})")
    if arr.dtype not in _TYPES:
        hint = " (convert with .astype(np.float32))" if arr.dtype == np.float64 else ""
        names = ", ".join(sorted(t.name for t in _TYPES))
        raise UsageError(f"{what} of dtype {arr.dtype} not supported; use one of {names}{hint}")
    return DeviceImage.from_numpy(np.ascontiguousarray(arr), dev), n, d


def _run(data, what: str, return_nan_count: bool, device: Device | None):
    img, n, d = _rows(data, what, device)
    red = reduce_buffer(img.buffer, n, d, img.dtype, img.device, count_nan=return_nan_count)
    return _finish(red, img.dtype, return_nan_count)  # reads back: img may go after


def bounds(points, return_nan_count: bool = False, device: Device | None = None):
    """Axis-aligned bounding box of a point set.

    Parameters
    ----------
    points
        ``N x D`` array (float32 for positions; D = 2, 3, 4, or up to 16), or a
        :class:`DeviceImage` of shape ``(N, D)``. Integer and float16 arrays work too.
    return_nan_count
        Also return how many NaN values each component held (they are ignored).
    device
        Device for numpy input (the default device when omitted).

    Returns
    -------
    lo, hi : numpy.ndarray
        Per-component minimum and maximum, length D, the input dtype. NaN where a
        component held only NaNs.
    nan_count : numpy.ndarray of int64, only with ``return_nan_count=True``
        NaN values ignored per component.

    Raises
    ------
    UsageError
        Empty input, wrong shape or unsupported dtype (float64: convert to float32).
    """
    return _run(points, "points", return_nan_count, device)


def minmax(img, return_nan_count: bool = False, device: Device | None = None):
    """Per-channel minimum and maximum of an image.

    Parameters
    ----------
    img
        ``H x W`` or ``H x W x C`` numpy array or :class:`DeviceImage`: uint8, uint16,
        float16, float32 (also int8/int16/int32/uint32), values on their own scale.
    return_nan_count, device
        As for :func:`bounds` (NaN counts per channel).

    Returns
    -------
    lo, hi[, nan_count]
        As for :func:`bounds`, one entry per channel (1 for an ``H x W`` image).
    """
    return _run(img, "image", return_nan_count, device)


# -- point files ------------------------------------------------------------------------

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def _read_obj(path) -> np.ndarray:
    """Vertex positions of an OBJ file: the first three numbers of each ``v`` line."""
    rows = []
    with open(path, "rb") as f:
        for lineno, line in enumerate(f, 1):
            if line.startswith(b"v ") or line.startswith(b"v\t"):
                parts = line.split()
                try:
                    rows.append((float(parts[1]), float(parts[2]), float(parts[3])))
                except (IndexError, ValueError):
                    raise UsageError(f"{path}:{lineno}: bad OBJ vertex line "
                                     f"{line.decode(errors='replace').strip()!r}") from None
    return np.array(rows, np.float32).reshape(-1, 3)


def _read_ply(path) -> np.ndarray:
    """x, y, z of the ``vertex`` element of an ASCII or binary PLY file."""
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise UsageError(f"{path} is not a PLY file (no 'ply' magic line)")
        fmt, elements = None, []  # elements: [name, count, [(prop, type) or (prop, None)]]
        while True:
            line = f.readline()
            if not line:
                raise UsageError(f"{path}: PLY header has no end_header")
            words = line.decode("ascii", errors="replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "format":
                fmt = words[1] if len(words) > 1 else None
            elif words[0] == "element":
                try:
                    count = int(words[2])
                    if count < 0:
                        raise ValueError
                except (IndexError, ValueError):
                    raise UsageError(f"{path}: bad PLY element line {line.decode(errors='replace').strip()!r} "
                                     "(expected: element NAME COUNT)") from None
                elements.append([words[1], count, []])
            elif words[0] == "property" and elements:
                if len(words) < 3 or (words[1] == "list" and len(words) < 5):
                    raise UsageError(f"{path}: bad PLY property line {line.decode(errors='replace').strip()!r}")
                if words[1] == "list":
                    elements[-1][2].append((words[-1], None))
                else:
                    if words[1] not in _PLY_TYPES:
                        raise UsageError(f"{path}: unknown PLY property type {words[1]!r}")
                    elements[-1][2].append((words[-1], _PLY_TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        names = [e[0] for e in elements]
        if "vertex" not in names:
            raise UsageError(f"{path}: PLY file has no vertex element")
        vi = names.index("vertex")
        _, count, props = elements[vi]
        pnames = [p for p, _ in props]
        if not all(a in pnames for a in "xyz"):
            raise UsageError(f"{path}: PLY vertex element lacks x, y or z (has {', '.join(pnames)})")
        if any(t is None for e in elements[: vi + 1] for _, t in e[2]):
            raise UsageError(f"{path}: PLY list properties before the vertices are not supported")
        if fmt == "ascii":
            skip = sum(e[1] for e in elements[:vi])
            lines = f.read().split(b"\n")
            body = [ln for ln in lines if ln.strip()][skip: skip + count]
            if len(body) < count:
                raise UsageError(f"{path}: PLY header announces {count} vertices but the file "
                                 f"holds {len(body)}; the file is truncated or its header is wrong")
            rows = [ln.split()[: len(props)] for ln in body]
            if any(len(r) < len(props) for r in rows):
                raise UsageError(f"{path}: a PLY vertex line has fewer than {len(props)} values")
            try:
                data = np.array(rows, dtype=np.float64)
            except ValueError:
                raise UsageError(f"{path}: bad ASCII PLY vertex data (not numbers)") from None
            cols = [pnames.index(a) for a in "xyz"]
            out = data[:, cols] if len(data) else np.zeros((0, 3))
        elif fmt in ("binary_little_endian", "binary_big_endian"):
            order = "<" if fmt == "binary_little_endian" else ">"
            for e in elements[:vi]:
                f.seek(e[1] * sum(np.dtype(t).itemsize for _, t in e[2]), 1)
            dt = np.dtype([(p, order + t) for p, t in props])
            left = os.fstat(f.fileno()).st_size - f.tell()
            if dt.itemsize * count > left:
                raise UsageError(f"{path}: PLY header announces {count} vertices but the file "
                                 f"holds {max(0, left) // dt.itemsize}; it is truncated or its header is wrong")
            raw = f.read(dt.itemsize * count)
            if len(raw) < dt.itemsize * count:
                raise UsageError(f"{path}: PLY file is truncated ({count} vertices announced)")
            v = np.frombuffer(raw, dt, count)
            out = np.stack([v["x"], v["y"], v["z"]], -1)
        else:
            raise UsageError(f"{path}: unknown PLY format {fmt!r}")
    return np.ascontiguousarray(out, np.float32)


def read_points(path, channels: str | None = None) -> np.ndarray:
    """Load an N x D point array from ``.npy`` (N x D), ``.obj`` (``v`` lines), ``.ply``
    (ASCII or binary vertex x, y, z) or an image through :func:`gpgpu_fx.io.read_image`
    (every pixel a point; ``channels`` such as ``"P.X,P.Y,P.Z"`` picks the components).
    float64 data is rounded to float32."""
    from pathlib import Path

    from ..errors import ImageIOError
    from ..io import check_regular

    p = Path(path)
    if not p.exists():
        raise ImageIOError(f"cannot read {path}: no such file")
    check_regular(p, "read")
    ext = p.suffix.lower()
    if ext == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except (ValueError, EOFError, OSError) as exc:
            raise UsageError(f"{path}: not a plain .npy array ({str(exc).splitlines()[0] or 'empty file'})") from None
        if arr.ndim != 2:
            raise UsageError(f"{path}: expected an N x D array, got shape {arr.shape}")
        if arr.dtype == np.float64:
            arr = arr.astype(np.float32)
    elif ext == ".obj":
        arr = _read_obj(p)
    elif ext == ".ply":
        arr = _read_ply(p)
    else:
        from ..io import read_image

        img = read_image(p, channels)
        arr = np.asarray(img).reshape(img.shape[0] * img.shape[1], -1)
        if arr.dtype == np.float64:
            arr = arr.astype(np.float32)
    return np.ascontiguousarray(arr)
