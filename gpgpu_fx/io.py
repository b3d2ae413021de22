"""Image files through OpenImageIO: channels and parts by name, windows and metadata kept.

``read_image`` returns an :class:`Image`, a numpy array that carries an :class:`ImageMeta`
(channel names, part, data and display windows, the file's attributes, its colour space
``oiio:ColorSpace``), and reads only the channels asked for. ``write_image`` carries the
metadata of the image it is given and keeps its pixel type (half stays half) unless
asked for another.

Writes never lose data (:func:`atomic_write_bytes`): the file is encoded in memory, copied
to a temporary file of this process beside the target with every write checked, flushed
to disk (fsync), checked for size and read back (the header of an image), and only then
renamed over the target. On any failure the old file is as it was, the temporary file is
gone, and an :class:`~gpgpu_fx.errors.ImageIOError` says why in one line. Temporary
names are unique per process (``.NAME.gfxtmp-HOST-PID-RANDOM.EXT``); a process removes
only its own (:func:`abandon_writes`, which the CLI calls on SIGINT/SIGTERM/SIGHUP) and
the ones left by dead processes on the same host (:func:`clean_stale_temps`).

Inputs must be regular files: a FIFO or a device is refused (reading one would hang).

Channel selectors (a comma-separated string or a list):

- a channel name of the chosen part (``R``, ``Z``) or a full name in any part
  (``ViewLayer.Normal.X``, ``P.X``);
- a layer prefix (``ViewLayer.Normal``, ``left``): every channel named ``prefix.*``;
- a part name (``rgba_left``): all channels of that part.
"""

from __future__ import annotations

import errno
import glob
import os
import re
import secrets
import socket
import stat
import threading
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .errors import ChannelError, ImageIOError, UsageError

try:
    import OpenImageIO as oiio
except ImportError as exc:  # pragma: no cover - hard dependency
    raise ImageIOError("OpenImageIO is not installed: `pip install OpenImageIO`") from exc

# attributes OIIO derives itself or that describe the file layout rather than the image;
# the colour space is kept (as oiio:ColorSpace, from which OIIO writes EXR's colorInteropID)
_SKIP_ATTRS = ("oiio:", "openexr:chunkCount", "openexr:lineOrder", "tiff:", "png:", "jpeg:",
               "Exif:", "exif:", "IPTC:", "XResolution", "YResolution", "ResolutionUnit", "BitsPerSample",
               "colorInteropID")
COLORSPACE = "oiio:ColorSpace"
_KEEP_ATTRS = (COLORSPACE,)
# OpenEXR's compression methods (oiiotool --compression); zip and dwa take a level: zip:4
EXR_COMPRESSIONS = ("none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab", "htj2k")
# what -d / dtype= accept, as oiiotool spells them, and numpy's names
PIXEL_TYPES = {"half": "half", "float": "float", "float16": "half", "float32": "float",
               "uint8": "uint8", "uint16": "uint16"}

_NP_OF = {"uint8": np.uint8, "uint16": np.uint16, "half": np.float16, "float": np.float32}
_OIIO_OF = {np.dtype(np.uint8): "uint8", np.dtype(np.uint16): "uint16",
            np.dtype(np.float16): "half", np.dtype(np.float32): "float"}


@dataclass
class ImageMeta:
    """What an :class:`Image` knows of where it came from.

    Windows are ``(x, y, width, height)`` as in OpenEXR: the data window is where the
    pixels are, the display window the frame they belong to.
    """

    channels: list[str]
    part: str | None = None
    part_index: int = 0
    data_window: tuple[int, int, int, int] | None = None
    display_window: tuple[int, int, int, int] | None = None
    attributes: dict[str, tuple[str, Any]] = field(default_factory=dict)
    formats: list[str] = field(default_factory=list)
    path: str | None = None
    file_format: str | None = None

    def with_channels(self, channels: Sequence[str]) -> "ImageMeta":
        """A copy describing the same pixels with other channel names."""
        return replace(self, channels=list(channels), formats=[], attributes=dict(self.attributes))

    @property
    def colorspace(self) -> str | None:
        """The file's ``oiio:ColorSpace`` (None when untagged: EXR is then scene-linear)."""
        v = self.attributes.get(COLORSPACE)
        return str(v[1]) if v else None

    @property
    def view(self) -> str | None:
        """The part's stereo view (``left``, ``right``), if it names one."""
        v = self.attributes.get("view")
        return str(v[1]) if v else None


class Image(np.ndarray):
    """A numpy array with :class:`ImageMeta` in ``.meta`` (slicing keeps it)."""

    meta: ImageMeta

    def __new__(cls, array: np.ndarray, meta: ImageMeta):
        obj = np.asarray(array).view(cls)
        obj.meta = meta
        return obj

    def __array_finalize__(self, obj):
        if obj is not None:
            self.meta = getattr(obj, "meta", None)


@dataclass
class PartInfo:
    """One part (subimage) of a file."""

    index: int
    name: str | None
    width: int
    height: int
    data_window: tuple[int, int, int, int]
    display_window: tuple[int, int, int, int]
    channels: list[str]
    formats: list[str]
    view: str | None = None
    tiled: bool = False
    compression: str | None = None


@dataclass
class FileInfo:
    """What ``gpgpu-fx info`` prints."""

    path: str
    file_format: str
    parts: list[PartInfo]

    def all_channels(self) -> list[str]:
        return [c for p in self.parts for c in p.channels]


def is_linear(meta: "ImageMeta | None", dtype=None) -> bool:
    """Whether pixels are scene-linear: by their ``oiio:ColorSpace`` tag (OpenColorIO's
    answer), else by their file (an untagged EXR or HDR is linear, PNG/JPEG/TIFF display-
    referred), else by ``dtype`` (float linear, integers display-referred)."""
    cs = meta.colorspace if meta is not None else None
    if cs:
        try:
            return bool(_color_config().isColorSpaceLinear(cs))
        except Exception:  # noqa: BLE001 - an unknown name: fall back to the file
            pass
    if meta is not None and meta.file_format:
        return meta.file_format in ("openexr", "hdr")
    return dtype is not None and np.dtype(dtype).kind == "f"


_CONFIG = None


def _color_config():
    global _CONFIG
    if _CONFIG is None:
        _CONFIG = oiio.ColorConfig()
    return _CONFIG


def check_regular(path: str | os.PathLike, action: str = "read") -> None:
    """ImageIOError unless ``path`` is a regular file (a FIFO or a device would hang a
    read or take a write without a rename)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # missing: the caller says so in its own words
    if not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
                if stat.S_ISSOCK(mode) else "not a regular file")
        raise ImageIOError(f"cannot {action} {path}: it is {kind}, not a regular file; give an image file")


def _first_line(text: str, default: str) -> str:
    """The first line of an OpenImageIO error text (read once: reading clears it), or ``default``."""
    lines = text.strip().splitlines()
    return lines[0] if lines else default


def _fail_open(path: Path) -> ImageIOError:
    detail = _first_line(oiio.geterror(), "unknown error")
    if "could not find a format reader" in detail or "not a valid" in detail.lower():
        detail = "not a readable image (damaged, truncated or of an unknown format)"
    return ImageIOError(f"cannot read {path}: {detail}")


def _open(path: str | os.PathLike):
    """An OIIO ImageInput, or the one-line ImageIOError saying why not."""
    p = Path(path)
    if not p.exists():
        raise ImageIOError(f"cannot read {p}: no such file")
    if p.is_dir():
        raise ImageIOError(f"cannot read {p}: it is a folder, not an image file")
    check_regular(p, "read")
    if not os.access(p, os.R_OK):
        raise ImageIOError(f"cannot read {p}: permission denied")
    # Keep stored values: OIIO would otherwise premultiply PNG/TIFF alpha on read.
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(p), config)
    if not inp:
        raise _fail_open(p)
    return inp


def _part_name(spec) -> str | None:
    return spec.getattribute("name") or spec.getattribute("oiio:subimagename")


def _windows(spec) -> tuple[tuple[int, int, int, int], tuple[int, int, int, int]]:
    return ((spec.x, spec.y, spec.width, spec.height),
            (spec.full_x, spec.full_y, spec.full_width, spec.full_height))


def _formats(spec) -> list[str]:
    if len(spec.channelformats):
        return [str(t) for t in spec.channelformats]
    return [str(spec.format)] * spec.nchannels


def _specs(inp) -> list:
    specs = []
    i = 0
    while inp.seek_subimage(i, 0):
        specs.append(inp.spec())
        i += 1
        if i > 10000:  # a damaged header could claim absurd counts
            break
    return specs


def image_info(path: str | os.PathLike) -> FileInfo:
    """Size, windows, parts, channel names and pixel types of an image file."""
    with _header(path) as (inp, specs):
        parts = []
        for i, s in enumerate(specs):
            dw, fw = _windows(s)
            parts.append(PartInfo(i, _part_name(s), s.width, s.height, dw, fw,
                                  list(s.channelnames), _formats(s), s.getattribute("view"),
                                  bool(s.tile_width), s.getattribute("compression")))
        return FileInfo(str(path), inp.format_name(), parts)


def _split(channels: str | Sequence[str]) -> list[str]:
    if isinstance(channels, str):
        return [c.strip() for c in channels.split(",") if c.strip()]
    if not isinstance(channels, (list, tuple)) or not all(isinstance(c, str) for c in channels):
        raise UsageError(f"channels must be names: a string 'R,G,B' or a list of strings, got {channels!r}")
    return list(channels)


def _resolve(specs: list, path, channels, part) -> tuple[int, list[int]]:
    """Pick the part and channel indices a selection means."""
    names = [_part_name(s) for s in specs]
    if part is not None:
        if isinstance(part, int) or (isinstance(part, str) and part.isdigit()):
            pi = int(part)
            if not 0 <= pi < len(specs):
                raise ChannelError(f"{path} has {len(specs)} part(s); part index {pi} is out of range")
        elif part in names:
            pi = names.index(part)
        elif isinstance(part, str):
            listing = ", ".join(repr(n) if n else f"{i} (unnamed)" for i, n in enumerate(names))
            raise ChannelError(f"{path} has no part {part!r}; its parts: {listing}")
        else:
            raise UsageError(f"part must be a name or an index, got {part!r}")
        candidates = [pi]
    else:
        candidates = list(range(len(specs)))
    if channels is None:
        pi = candidates[0]
        return pi, list(range(specs[pi].nchannels))
    wanted = _split(channels)
    if not wanted:
        raise UsageError("empty channel selection")
    for pi in candidates:
        chs = list(specs[pi].channelnames)
        found: list[int] = []
        ok = True
        for w in wanted:
            if w in chs:
                found.append(chs.index(w))
            elif names[pi] == w:
                found.extend(range(len(chs)))
            elif names[pi] and f"{names[pi]}.{w}" in chs:  # short name inside a layered part
                found.append(chs.index(f"{names[pi]}.{w}"))
            else:
                pref = [i for i, c in enumerate(chs) if c.startswith(w + ".")]
                if pref:
                    found.extend(pref)
                else:
                    ok = False
                    break
        if ok:
            return pi, found
    listing = "; ".join(
        (f"part {i} {names[i]!r}: " if len(specs) > 1 else "") + ", ".join(specs[i].channelnames)
        for i in candidates
    )
    raise ChannelError(f"{path} has no channel(s) {', '.join(wanted)} in one part; it has: {listing}")


def _runs(idx: list[int]) -> list[tuple[int, int]]:
    """Contiguous [begin, end) runs of channel indices, in order."""
    runs: list[tuple[int, int]] = []
    for i in idx:
        if runs and runs[-1][1] == i:
            runs[-1] = (runs[-1][0], i + 1)
        else:
            runs.append((i, i + 1))
    return runs


def _attrs(spec) -> dict[str, tuple[str, Any]]:
    out = {}
    for a in spec.extra_attribs:
        if a.name not in _KEEP_ATTRS and (any(a.name.startswith(s) for s in _SKIP_ATTRS)
                                          or a.name == "name"):
            continue
        out[a.name] = (str(a.type), a.value)
    return out


@contextmanager
def _header(path):
    """The open file and its part specs (closed on exit)."""
    inp = _open(path)
    try:
        specs = _specs(inp)
        if not specs:
            raise _fail_open(Path(path))
        yield inp, specs
    finally:
        inp.close()


def header_attributes(path: str | os.PathLike, part: int = 0) -> dict[str, tuple[str, Any]]:
    """The attributes :class:`ImageMeta` would carry for ``part``, from the header alone."""
    with _header(path) as (_, specs):
        if not 0 <= part < len(specs):
            raise ChannelError(f"{path} has {len(specs)} part(s); part index {part} is out of range")
        return _attrs(specs[part])


def resolve_channels(path: str | os.PathLike, channels: str | Sequence[str] | None = None,
                     part: str | int | None = None) -> tuple[int, list[str]]:
    """Which part and channel names a selection means, from the header alone.

    Raises the same :class:`ChannelError` as :func:`read_image` would, without reading
    any pixels (pipelines validate a whole sequence this way before starting).
    """
    with _header(path) as (_, specs):
        pi, idx = _resolve(specs, path, channels, part)
        return pi, [specs[pi].channelnames[i] for i in idx]


def read_image(path: str | os.PathLike, channels: str | Sequence[str] | None = None,
               part: str | int | None = None, dtype=None) -> Image:
    """Read pixels, only of the channels asked for.

    Parameters
    ----------
    path
        Any format OpenImageIO reads (PNG, JPEG, TIFF, OpenEXR, ...).
    channels
        Selector (see module docs); all channels of the part when omitted.
    part
        Part (subimage) name or index; searched in order when omitted.
    dtype
        numpy dtype to convert to; by default the stored type (uint8, uint16,
        float16 or float32; mixed types read as float32).

    Returns
    -------
    Image
        ``H x W`` for one channel, else ``H x W x C``, with ``.meta``.

    Raises
    ------
    ImageIOError
        Missing, unreadable or damaged file.
    ChannelError
        A channel or part that is not in the file (the message lists what is).
    """
    with _header(path) as (inp, specs):
        pi, idx = _resolve(specs, path, channels, part)
        spec = specs[pi]
        fmts = _formats(spec)
        sel_fmts = [fmts[i] for i in idx]
        if dtype is not None:
            np_dt = np.dtype(_NP_OF[pixel_type(dtype)])
            fmt = _OIIO_OF[np_dt]
        else:
            kinds = set(sel_fmts)
            fmt = sel_fmts[0] if len(kinds) == 1 and sel_fmts[0] in _NP_OF else "float"
            np_dt = np.dtype(_NP_OF[fmt])
        pieces = []
        for b, e in _runs(idx):
            px = inp.read_image(pi, 0, b, e, fmt)
            if px is None:
                detail = _first_line(inp.geterror() or oiio.geterror(), "damaged pixel data")
                raise ImageIOError(f"cannot read {path}: {detail}")
            px = np.asarray(px)
            if px.ndim == 2:
                px = px[:, :, None]
            pieces.append(px)
        arr = pieces[0] if len(pieces) == 1 else np.concatenate(pieces, axis=2)
        if arr.dtype != np_dt:
            arr = arr.astype(np_dt)
        if arr.shape[2] == 1:
            arr = arr[:, :, 0]
        arr = np.ascontiguousarray(arr)
        dw, fw = _windows(spec)
        meta = ImageMeta(
            channels=[spec.channelnames[i] for i in idx],
            part=_part_name(spec),
            part_index=pi, data_window=dw, display_window=fw, attributes=_attrs(spec),
            formats=sel_fmts, path=str(path), file_format=inp.format_name(),
        )
        return Image(arr, meta)


def read_parts(path: str | os.PathLike) -> list[Image]:
    """Every part of a file, all channels, each with its own metadata."""
    info = image_info(path)
    return [read_image(path, part=p.index) for p in info.parts]


def _default_names(n: int) -> list[str]:
    return {1: ["Y"], 2: ["Y", "A"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}.get(
        n, [f"C{i}" for i in range(n)])


default_channel_names = _default_names

_INT_FORMATS = {".png": ("uint8", "uint16"), ".jpg": ("uint8",), ".jpeg": ("uint8",),
                ".bmp": ("uint8",), ".tga": ("uint8",), ".ppm": ("uint8", "uint16"),
                ".pgm": ("uint8", "uint16")}
_FLOAT_ONLY = {".exr": ("half", "float"), ".hdr": ("float",)}


def pixel_type(dtype) -> str | None:
    """An oiiotool pixel type name (``half``, ``float``, ``uint8``, ``uint16``) for ``dtype``
    given as such a name, a numpy name or a numpy dtype; None for None."""
    if dtype is None:
        return None
    if isinstance(dtype, str) and dtype in PIXEL_TYPES:
        return PIXEL_TYPES[dtype]
    try:
        t = _OIIO_OF.get(np.dtype(dtype))
    except TypeError:
        t = None
    if t is None:
        raise UsageError(f"pixel type {dtype!r} is not one of half, float, uint8, uint16")
    return t


def _file_type(path: Path, arr: np.ndarray, want: str | None = None) -> str:
    """The pixel type the file gets: ``want`` when given (a UsageError if the format cannot
    hold it), else the array's own type where the format holds it."""
    ext = path.suffix.lower()
    allowed = _INT_FORMATS.get(ext) or _FLOAT_ONLY.get(ext)
    if want is not None:
        if allowed is not None and want not in allowed:
            raise UsageError(f"{path.name}: a {ext} file holds {' or '.join(allowed)} pixels, "
                             f"not {want}; pick another type or file format")
        return want
    have = _OIIO_OF.get(arr.dtype)
    if ext == ".exr":
        if arr.dtype.kind in "iub":
            return "half" if arr.dtype == np.uint8 else "float"
        return "half" if arr.dtype == np.float16 else "float"
    if allowed is None:  # TIFF and others take every type
        return have or "float"
    if have in allowed:
        return have
    if arr.dtype.kind in "iu" and arr.dtype not in (np.uint8, np.uint16):
        top = int(arr.max()) if arr.size else 0
        return "uint16" if top > 255 and "uint16" in allowed else allowed[0]
    return allowed[-1] if arr.dtype == np.uint16 else allowed[0]


def _prepare(path: Path, arr: np.ndarray, fmt: str) -> np.ndarray:
    """Convert pixels to what the file holds.

    Float to 8/16-bit is scaled from 0..1 (values outside are clipped, with a warning);
    8/16-bit to float is scaled to 0..1; other integers keep their values (they must fit
    the file's type: 0..255 in an 8-bit file); float64 is rounded to float32.
    """
    if arr.dtype == np.bool_:
        raise UsageError(f"{path.name}: cannot write a boolean array; convert it to uint8 "
                         "(0/255) or float (0/1) first")
    if arr.dtype.kind == "c" or arr.dtype.kind not in "fiub":
        raise UsageError(f"{path.name}: cannot write an array of {arr.dtype} as an image")
    if arr.dtype == np.float64:
        arr = arr.astype(np.float32)
    if arr.dtype.kind == "f" and fmt in ("uint8", "uint16"):
        finite = arr[np.isfinite(arr)]
        if finite.size and (finite.min() < 0 or finite.max() > 1):
            warnings.warn(f"{path.name}: float values outside 0..1 are clipped to fit {fmt}",
                          stacklevel=4)
        top = 255 if fmt == "uint8" else 65535
        return np.round(np.clip(np.nan_to_num(arr), 0, 1) * top).astype(_NP_OF[fmt])
    if arr.dtype == np.uint16 and fmt == "uint8":
        return ((arr.astype(np.uint32) + 128) // 257).astype(np.uint8)
    if arr.dtype == np.uint8 and fmt == "uint16":
        return arr.astype(np.uint16) * 257
    if arr.dtype == np.uint8 and fmt in ("half", "float"):
        return arr.astype(np.float32) / 255.0
    if arr.dtype == np.uint16 and fmt in ("half", "float"):
        return arr.astype(np.float32) / 65535.0
    if arr.dtype.kind in "iu" and arr.dtype not in (np.uint8, np.uint16):
        if fmt in ("uint8", "uint16"):
            top = 255 if fmt == "uint8" else 65535
            lo, hi = (int(arr.min()), int(arr.max())) if arr.size else (0, 0)
            if lo < 0 or hi > top:
                raise UsageError(f"{path.name}: integer values {lo}..{hi} do not fit a {fmt} "
                                 f"file (0..{top}); scale them, or write float to an .exr/.tif")
            return arr.astype(_NP_OF[fmt])
        return arr.astype(np.float32)
    return arr


def _views_held(names: Sequence[str], views: Sequence[str]) -> list[str]:
    """The views of a multi-view part that ``names`` hold channels of (OpenEXR's rule: the
    view is a channel name's next-to-last component; unprefixed channels are the first,
    default view's)."""
    held = set()
    for n in names:
        comps = n.split(".")
        held.add(comps[-2] if len(comps) >= 2 and comps[-2] in views else views[0])
    return [v for v in views if v in held]


def _spec_for(path: Path, arr: np.ndarray, channels, meta: ImageMeta | None,
              dtype: str | None = None, compression: str | None = None):
    if arr.ndim not in (2, 3):
        raise UsageError(f"cannot write an array of shape {arr.shape} as an image")
    if arr.size == 0:
        raise UsageError(f"cannot write an empty image (shape {arr.shape}) to {path.name}")
    h, w = arr.shape[:2]
    n = 1 if arr.ndim == 2 else arr.shape[2]
    fmt = _file_type(path, arr, pixel_type(dtype))
    spec = oiio.ImageSpec(w, h, n, fmt)
    names = _split(channels) if channels is not None else (
        meta.channels if meta is not None and len(meta.channels) == n else _default_names(n))
    if len(names) != n:
        raise UsageError(f"{len(names)} channel names given for an image of {n} channels")
    spec.channelnames = tuple(names)
    arr = arr.reshape(h, w, n)  # OIIO reads a 2-D array as one scanline per row of *pixels*
    if "A" in names:
        spec.alpha_channel = names.index("A")
        spec.attribute("oiio:UnassociatedAlpha", 1)  # pixels are written as given
    if meta is not None:
        same_format = meta.file_format in (None, _format_of(path))
        for k, (t, v) in meta.attributes.items():
            if k == "compression" and not same_format:
                continue  # one format's compression names mean nothing to another's writer
            if k == "multiView":
                held = _views_held(names, list(v) if isinstance(v, (list, tuple)) else [v])
                if len(held) < 2:
                    if held and "view" not in meta.attributes:
                        spec.attribute("view", held[0])
                    continue  # do not claim views the output does not hold
                spec.attribute(k, oiio.TypeDesc(f"string[{len(held)}]"), tuple(held))
                continue
            try:
                spec.attribute(k, oiio.TypeDesc(t), v)
            except Exception:  # noqa: BLE001 - an odd attribute is not worth failing a write
                pass
        if meta.part:
            spec.attribute("name", meta.part)
        if meta.data_window and meta.display_window and meta.data_window[2:] == (w, h):
            spec.x, spec.y = meta.data_window[:2]
            spec.full_x, spec.full_y, spec.full_width, spec.full_height = meta.display_window
        elif meta.display_window and meta.display_window[2:] == (w, h) and meta.data_window is None:
            spec.full_x, spec.full_y = meta.display_window[:2]
            spec.x, spec.y = meta.display_window[:2]
    if compression is not None:
        if path.suffix.lower() == ".exr":
            method = compression.split(":")[0]
            if method not in EXR_COMPRESSIONS:
                raise UsageError(f"unknown EXR compression {compression!r}; choose one of "
                                 f"{', '.join(EXR_COMPRESSIONS)} (zip:N and dwaa:N take a level)")
        spec.attribute("compression", compression)
    return spec, _prepare(path, arr, fmt)


def _format_of(path: Path) -> str | None:
    ext = path.suffix.lower().lstrip(".")
    return {"exr": "openexr", "tif": "tiff", "tiff": "tiff", "png": "png", "jpg": "jpeg",
            "jpeg": "jpeg", "bmp": "bmp", "tga": "targa", "hdr": "hdr", "ppm": "pnm",
            "pgm": "pnm"}.get(ext)


def write_image(path: str | os.PathLike, img, channels: str | Sequence[str] | None = None,
                meta: ImageMeta | None = None, *, dtype: str | None = None,
                compression: str | None = None) -> None:
    """Write ``img`` (numpy, :class:`Image` or DeviceImage) atomically and verified.

    Parameters
    ----------
    path
        Output file; the extension picks the format.
    img
        ``H x W`` or ``H x W x C``. float16 and float32 keep their type where the format
        holds it (EXR: half stays half), uint8/uint16 likewise. 8-bit formats get uint8:
        float data in 0..1 is scaled (values outside are clipped with a warning), other
        integer arrays must hold 0..255 (0..65535 for 16-bit PNG) and keep their values.
        float64 is rounded to float32. EXR gets half for float16 and uint8 input (scaled
        to 0..1), float otherwise.
    channels
        Channel names; by default the image's own (``meta``) or Y / YA / RGB / RGBA.
    meta
        Windows, part name, view and attributes (``oiio:ColorSpace`` included) to carry;
        by default ``img.meta`` when it has one.
    dtype
        Pixel type in the file, as ``oiiotool -d``: ``"half"``, ``"float"``, ``"uint8"``,
        ``"uint16"`` (or a numpy dtype); default: the array's own, as above.
    compression
        As ``oiiotool --compression``: for EXR ``none``, ``rle``, ``zips``, ``zip``,
        ``piz``, ``pxr24``, ``b44``, ``b44a``, ``dwaa``, ``dwab`` (``zip:4`` gives a level);
        default: the source file's (carried in ``meta``), else the writer's.

    Raises
    ------
    ImageIOError
        The file could not be written (full disk, permission, read-only file system,
        too long a name); the old file, if any, is unchanged and no temporary is left.
    UsageError
        Data the format cannot hold (shape, channel count, pixel type).
    """
    from .image import as_numpy

    path = Path(path)
    if meta is None:
        meta = getattr(img, "meta", None)
        meta = meta if isinstance(meta, ImageMeta) else None
    arr = as_numpy(img)
    _write_specs(path, [_spec_for(path, np.ascontiguousarray(arr), channels, meta, dtype, compression)])


def write_parts(path: str | os.PathLike, images: Iterable, *, dtype: str | None = None,
                compression: str | None = None) -> None:
    """Write several images as the parts of one multi-part OpenEXR file, atomically.

    Each image's ``meta`` (an :class:`Image`) gives its part name, channels, view and
    windows; ``dtype`` and ``compression`` as :func:`write_image` (for every part).
    """
    from .image import as_numpy

    path = Path(path)
    if path.suffix.lower() != ".exr":
        raise UsageError(f"multi-part output needs an .exr file, not {path.name}")
    prepared = []
    used = set()
    for i, img in enumerate(images):
        arr = np.ascontiguousarray(as_numpy(img))
        meta = getattr(img, "meta", None)
        spec, data = _spec_for(path, arr, None, meta if isinstance(meta, ImageMeta) else None,
                               dtype, compression)
        name = spec.getattribute("name") or f"part{i}"
        if name in used:
            raise UsageError(f"two parts named {name!r}")
        used.add(name)
        spec.attribute("name", name)
        prepared.append((spec, data))
    if not prepared:
        raise UsageError("no parts to write")
    full = {(s.full_x, s.full_y, s.full_width, s.full_height) for s, _ in prepared}
    if len(full) > 1:  # OpenEXR requires one display window for all parts
        raise UsageError(f"{path.name}: the parts' display windows differ ({sorted(full)}); "
                         "write them to separate files")
    _write_specs(path, prepared)


# -- atomic, verified writes ------------------------------------------------------------

TEMP_MARK = "gfxtmp"
_HOST = re.sub(r"[^A-Za-z0-9]", "", socket.gethostname())[:24] or "host"
_TEMP_RX = re.compile(r"^\.(?P<name>.+)\." + TEMP_MARK + r"-(?P<host>[A-Za-z0-9]+)-(?P<pid>\d+)-[0-9a-f]+")
_MEMFD = hasattr(os, "memfd_create") and os.path.isdir("/proc/self/fd")


class _Temps:
    """The temporary files this process has open, so a signal can remove them."""

    lock = threading.Lock()
    paths: set[str] = set()
    abandoned = False


def _temp_name(path: Path) -> Path:
    tag = f".{TEMP_MARK}-{_HOST}-{os.getpid()}-{secrets.token_hex(4)}{path.suffix}"
    name = path.name
    room = 255 - len(tag) - 1
    if len(name.encode()) > room:  # keep the temporary's name within NAME_MAX
        name = name.encode()[: max(1, room)].decode(errors="ignore") or "x"
    return path.with_name(f".{name}{tag}")


def abandon_writes() -> int:
    """Remove every temporary file this process has open and refuse new writes (the CLI
    calls this on SIGINT, SIGTERM and SIGHUP). Returns how many were removed."""
    with _Temps.lock:
        _Temps.abandoned = True
        n = 0
        for t in list(_Temps.paths):
            try:
                os.unlink(t)
                n += 1
            except OSError:
                pass
        _Temps.paths.clear()
        return n


def own_temp_files() -> list[str]:
    """The temporary files this process is writing now."""
    with _Temps.lock:
        return sorted(_Temps.paths)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temps(path: str | os.PathLike) -> int:
    """Remove temporary files for ``path`` left by processes that no longer run on this
    host (a SIGKILLed run); another live process's temporaries are never touched."""
    p = Path(path)
    if not p.parent.is_dir():
        return 0
    n = 0
    for t in p.parent.glob(f".{glob.escape(p.name)}.{TEMP_MARK}-*"):
        m = _TEMP_RX.match(t.name)
        if m is None or m.group("host") != _HOST:
            continue
        pid = int(m.group("pid"))
        if pid == os.getpid() or _pid_alive(pid):
            continue
        try:
            t.unlink()
            n += 1
        except OSError:
            pass
    return n


def _reason(exc: OSError) -> str:
    text = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded",
            errno.EACCES: "permission denied", errno.EPERM: "permission denied",
            errno.EROFS: "read-only file system", errno.ENAMETOOLONG: "file name too long",
            errno.ENOTDIR: "a parent is not a folder", errno.EISDIR: "it is a folder",
            errno.EIO: "input/output error", errno.EFBIG: "file too large"}
    return text.get(exc.errno, exc.strerror or str(exc))


def _failed(path: Path, why: str, existed: bool) -> ImageIOError:
    kept = f"{path.name} is unchanged" if existed else "nothing was written"
    return ImageIOError(f"cannot write {path}: {why} ({kept})")


def atomic_write_bytes(path: str | os.PathLike, data: bytes | None = None, *,
                       fill=None, verify=None) -> None:
    """Write a file so that it is either whole and new or untouched.

    ``data`` (bytes), or ``fill(fd, temp_path)`` writing into the open temporary and
    returning its byte count (None: not known), goes to a temporary file beside ``path``: every write is
    checked, the file is fsynced and closed, its size checked, ``verify(temp_path)`` (if
    given) reads it back, and only then is it renamed over ``path`` (and the folder
    fsynced). Any failure raises a one-line ImageIOError; the old file stays as it was
    and the temporary is removed.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:  # a name too long, a parent that is a file
        raise _failed(path, _reason(exc), False) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise ImageIOError(f"cannot write {path}: it is a folder")
    check_regular(path, "write")
    existed = st is not None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _failed(path, f"cannot create its folder: {_reason(exc)}", existed) from None
    tmp = _temp_name(path)
    with _Temps.lock:
        if _Temps.abandoned:
            raise ImageIOError(f"cannot write {path}: interrupted")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise _failed(path, _reason(exc), existed) from None
        _Temps.paths.add(str(tmp))
    try:
        try:
            size = fill(fd, str(tmp)) if fill is not None else _write_bytes(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        got = os.stat(tmp).st_size
        if size is not None and got != size:
            raise _failed(path, f"wrote {got} of {size} bytes", existed)
        if verify is not None:
            verify(str(tmp))
        os.replace(tmp, path)
        with _Temps.lock:
            _Temps.paths.discard(str(tmp))
        _fsync_dir(path.parent)
    except BaseException as exc:
        with _Temps.lock:
            _Temps.paths.discard(str(tmp))
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, ImageIOError):
            raise _failed(path, _reason(exc), existed) from None
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 text (JSON, reports)."""
    atomic_write_bytes(path, text.encode())


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a folder; the rename itself is atomic
    finally:
        os.close(fd)


def _write_bytes(fd: int, data: bytes) -> int:
    """Write all of ``data`` to ``fd``, every write checked (a short write continues)."""
    view = memoryview(data)
    off = 0
    while off < len(view):
        off += os.write(fd, view[off:])
    return len(view)


def _copy_fd(src: int, dst: int, size: int) -> int:
    """Copy ``size`` bytes from ``src`` (offset 0) into ``dst``, every write checked."""
    off = 0
    while off < size:
        try:
            n = os.sendfile(dst, src, off, size - off)
        except OSError as exc:
            if exc.errno in (errno.EINVAL, errno.ENOSYS):  # no sendfile here: plain writes
                chunk = os.pread(src, min(size - off, 1 << 22), off)
                n = os.write(dst, chunk)
            else:
                raise
        if n == 0:
            raise OSError(errno.EIO, "short write")
        off += n
    return size


def _encode(target: Path, name: str, prepared: list) -> None:
    """OpenImageIO writes ``prepared`` (spec, pixels) pairs as the parts of file ``name``,
    in the format of ``target``'s extension."""
    out = oiio.ImageOutput.create(str(target))
    if out is None:
        raise UsageError(f"cannot write {target}: {oiio.geterror().strip() or 'unknown image format'}")

    def failed() -> ImageIOError:
        return ImageIOError(f"cannot write {target}: {_first_line(out.geterror(), 'the writer failed')}")

    multi = len(prepared) > 1
    if multi and not out.supports("multiimage"):
        raise failed()
    if not out.open(name, [s for s, _ in prepared] if multi else prepared[0][0]):
        raise failed()
    ok = True
    try:
        for k, (spec, data) in enumerate(prepared):
            if k and not out.open(name, spec, "AppendSubimage"):
                ok = False
                break
            if not out.write_image(data):
                ok = False
                break
    finally:
        closed = out.close()
    if not ok or not closed:
        raise failed()


def _verify_image(target: Path, prepared: list):
    """A read-back check of a written image file: every part's header as written."""

    def verify(tmp: str) -> None:
        config = oiio.ImageSpec()
        inp = oiio.ImageInput.open(tmp, config)
        if not inp:
            raise ImageIOError(f"cannot write {target}: the written file does not read back "
                               f"({_first_line(oiio.geterror(), 'unreadable')})")
        try:
            for k, (spec, _) in enumerate(prepared):
                if not inp.seek_subimage(k, 0):
                    raise ImageIOError(f"cannot write {target}: part {k} is missing on read-back")
                s = inp.spec()
                if (s.width, s.height, s.nchannels) != (spec.width, spec.height, spec.nchannels):
                    raise ImageIOError(f"cannot write {target}: read back {s.width}x{s.height}x"
                                       f"{s.nchannels}, wrote {spec.width}x{spec.height}x{spec.nchannels}")
        finally:
            inp.close()

    return verify


def _write_specs(path: Path, prepared: list) -> None:
    """Write (spec, pixels) pairs as the parts of ``path``: encoded in memory (a memfd on
    Linux, so a full disk can never reach the encoder: libjpeg exits the process on a
    failed write), then committed by :func:`atomic_write_bytes`."""
    if _MEMFD:
        mfd = os.memfd_create("gpgpu_fx", getattr(os, "MFD_CLOEXEC", 0))
        try:
            _encode(path, f"/proc/self/fd/{mfd}", prepared)
            size = os.fstat(mfd).st_size
            atomic_write_bytes(path, fill=lambda fd, _: _copy_fd(mfd, fd, size),
                               verify=_verify_image(path, prepared))
        finally:
            os.close(mfd)
        return

    def fill(fd: int, tmp: str) -> None:  # no memfd: the encoder writes the temporary itself
        _encode(path, tmp, prepared)
        return None

    atomic_write_bytes(path, fill=fill, verify=_verify_image(path, prepared))
