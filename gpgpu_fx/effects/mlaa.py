"""Morphological antialiasing (MLAA) on OpenCL buffers.

After A. Reshetov, "Morphological Antialiasing" (HPG 2009), as Intel's article "MLAA:
Efficiently Moving Antialiasing from the GPU to the CPU" (2011) implements it:
discontinuity flags, L/Z/U shapes along each edge line, trapezoid-area blending, and the
vertical pass run as the horizontal code on the transposed image. The kernels are in
``clkernels/mlaa.cl``; :mod:`gpgpu_fx.reference.mlaa` is the same algorithm in numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._shared import MLAA_BUMP_LENGTH
from ..colour import colorspace_of, display_referred
from ..errors import UsageError
from ..image import DeviceImage, EffectIO
from ..registry import register
from ..runtime import Device

EDGE_MODES = {"color": 0, "luma": 1, "depth": 2}
VERTICAL_MODES = ("transpose", "direct", "explicit")
MODES = {"fit": 1, "article": 0}
DEFAULT_MAX_SEARCH = 64
FLAG_H, FLAG_V = 1, 2
_TBAND = 16  # rows per work-item of mlaa_transpose (TBAND in mlaa.cl)


def _tiles(h: int) -> tuple[int]:
    return (-(-h // _TBAND),)


# the MlaaPass record of clkernels/mlaa.cl, field for field
PASS_FIELDS = np.dtype([(f, "<u4" if f in ("prim", "cross") else "<i4") for f in (
    "n", "nl", "along", "across", "lalong", "lacross", "oalong", "oacross", "ostride", "onext",
    "oprev", "prim", "cross", "maxs", "refine", "thr")])


def _local(dev: Device) -> int:
    # one fixed local size per device (docs/pocl.md#local-size)
    return 4 if dev.is_cpu else 64


@dataclass
class _Planes:
    """Intermediate device planes of one call."""

    fl: DeviceImage  # flags, a byte per pixel: bit 0 H (differs from below), bit 1 V (from the right)
    lu: DeviceImage  # 8-bit luma (the refinement reads it)
    wts: DeviceImage | None  # packed weights, 4 bytes per pixel: from below, above, right, left
    temps: list

    def release(self) -> None:
        for t in self.temps:
            t.release()


def _options(pix: int, ch: int, edges: str, mode: str = "fit") -> str:
    # pixel layout, channel count and mode are build options (one program per layout, the
    # loops unroll); sizes stay kernel arguments
    return (f"-DPIX={pix} -DCH={ch} -DEDGES={EDGE_MODES[edges]} -DMODE={MODES[mode]} "
            f"-DBUMP_LENGTH={MLAA_BUMP_LENGTH!r}f")


def _pix_kind(img: DeviceImage) -> int:
    """PIX of mlaa.cl: 0 uint8 RGBA, 1 other uint8, 2 float32, 3 float16."""
    if img.dtype == np.uint8:
        return 0 if img.channels == 4 else 1
    if img.dtype == np.float32:
        return 2
    if img.dtype == np.float16:
        return 3
    raise UsageError(f"mlaa supports uint8, uint16, float16 and float32 images, not {img.dtype}")


def _check(threshold: float, edges: str, max_search: int, vertical: str, depth_threshold: float,
           mode: str = "fit") -> None:
    if mode not in MODES:
        raise UsageError(f"unknown mlaa mode {mode!r}; choose one of {', '.join(MODES)}")
    if edges not in EDGE_MODES:
        raise UsageError(f"unknown mlaa edge mode {edges!r}; choose one of {', '.join(EDGE_MODES)}")
    if vertical not in VERTICAL_MODES:
        raise UsageError(f"unknown vertical pass {vertical!r}; choose {', '.join(VERTICAL_MODES)}")
    if not np.isfinite(threshold) or threshold <= 0:
        raise UsageError(f"mlaa threshold must be a positive number on the 0-255 scale, got {threshold}")
    if int(max_search) < 1:
        raise UsageError(f"max_search must be at least 1 pixel, got {max_search}")
    if not np.isfinite(depth_threshold) or depth_threshold <= 0:
        raise UsageError(f"depth_threshold must be a positive relative difference, got {depth_threshold}")


def _passes(src: DeviceImage, depth: DeviceImage | None, threshold: float, edges: str,
            max_search: int, refine: bool, depth_threshold: float, vertical: str,
            weights: bool = True, mode: str = "fit", det: DeviceImage | None = None) -> _Planes:
    """Flags and (unless ``weights`` is False) the packed weight plane, on the device.

    ``vertical``: ``"transpose"`` runs the horizontal code on the transposed flags and
    writes the results at their transposed-back positions; ``"direct"`` runs the same code
    walking columns in place; ``"explicit"`` (tests) writes a transposed weight plane and
    transposes it back with a separate kernel. ``det``: the image edges are found on
    (display-referred 8-bit, see :func:`display_referred`) when it is not ``src``.
    """
    dev = src.device
    pix = _pix_kind(src)
    h, w, ch = src.height, src.width, src.channels
    opts = _options(pix, ch, edges, mode)
    loc = (_local(dev),)
    i32 = np.int32
    temps: list = []

    def plane(shape, dtype) -> DeviceImage:
        p = DeviceImage.empty(shape, dtype, dev)
        temps.append(p)
        return p

    fl, lu = plane((h, w), np.uint8), plane((h, w), np.uint8)
    wts = plane((h, w, 4), np.uint8)
    det = src if det is None else det
    k = dev.kernel("mlaa.cl", "mlaa_edges", _options(_pix_kind(det), det.channels, edges, mode))
    dev.launch(k, (h,), loc, det.buffer, None if depth is None else depth.buffer, fl.buffer, lu.buffer,
               wts.buffer, i32(w), i32(h), np.float32(threshold), np.float32(depth_threshold),
               label="mlaa edges")
    if not weights:
        return _Planes(fl, lu, None, temps)
    fit = mode == "fit"
    kw = dev.kernel("mlaa.cl", "mlaa_weights_fit" if fit else "mlaa_weights", opts)
    # mode "fit" compares 8-bit lumas at X junctions: |d| < threshold, d whole
    thr = int(np.ceil(threshold)) if fit else 0

    def edge_pass(flags, n, nl, strides, lstrides, out, ostrides, obytes, bits, label):
        # one weights launch: `nl` edge lines of `n` pixels, a work-item per line
        rec = np.array((n, nl, *strides, *lstrides, *ostrides, *obytes, *bits, max_search,
                        bool(refine), thr), PASS_FIELDS)
        dev.launch(kw, (nl,), loc, flags.buffer, lu.buffer, out.buffer, rec[()], label=label)

    # horizontal pass: edge lines between rows; bytes 0 (from below) and 1 (from above)
    edge_pass(fl, w, h, (1, w), (1, w), wts, (1, w), (4, 0, 1), (FLAG_H, FLAG_V), "mlaa horizontal")
    # vertical pass: bytes 2 (from the right) and 3 (from the left)
    if vertical == "direct":
        edge_pass(fl, h, w, (w, 1), (w, 1), wts, (w, 1), (4, 2, 3), (FLAG_V, FLAG_H), "mlaa vertical direct")
        return _Planes(fl, lu, wts, temps)
    kt = dev.kernel("mlaa.cl", "mlaa_transpose", opts)
    flt = plane((w, h), np.uint8)
    dev.launch(kt, _tiles(h), loc, fl.buffer, flt.buffer, i32(w), i32(h), label="mlaa transpose")
    if vertical == "explicit":
        wt = plane((w, h, 2), np.uint8)
        dev.fill_zero(wt.buffer, wt.nbytes)
        edge_pass(flt, h, w, (1, h), (w, 1), wt, (1, h), (2, 0, 1), (FLAG_H, FLAG_V), "mlaa vertical (transposed)")
        ku = dev.kernel("mlaa.cl", "mlaa_untranspose", opts)
        dev.launch(ku, (h,), loc, wt.buffer, wts.buffer, i32(w), i32(h), label="mlaa transpose back")
    else:
        edge_pass(flt, h, w, (1, h), (w, 1), wts, (w, 1), (4, 2, 3), (FLAG_H, FLAG_V), "mlaa vertical (transposed)")
    return _Planes(fl, lu, wts, temps)


def _prepare(image, depth, edges: str, device: Device | None):
    """EffectIO, the input on the device (float16 stays half), depth on the device."""
    io = EffectIO(image if isinstance(image, DeviceImage) else np.asarray(image), device)
    src = io.image
    _pix_kind(src)
    if not 1 <= src.channels <= 4:
        raise UsageError(f"mlaa needs 1 to 4 channels, got {src.channels}")
    d = None
    if edges == "depth":
        if depth is None:
            raise UsageError("edges='depth' needs a depth image (depth=..., or --depth-channel on the CLI)")
        if isinstance(depth, DeviceImage):
            if depth.dtype != np.float32 or depth.channels != 1:
                raise UsageError(f"depth must be a float32 H x W image, got {depth.dtype} x {depth.channels}")
            d = depth
        else:
            arr = np.asarray(depth, np.float32)
            if arr.ndim == 3 and arr.shape[2] == 1:
                arr = arr[..., 0]
            if arr.ndim != 2:
                raise UsageError(f"depth must be H x W, got shape {arr.shape}")
            d = io.input(np.ascontiguousarray(arr), "depth")
        if d.shape[:2] != src.shape[:2]:
            raise UsageError(f"depth is {d.shape[1]}x{d.shape[0]} but the image is {src.width}x{src.height}")
    elif depth is not None:
        raise UsageError("a depth image was given but edges is not 'depth'; pass edges='depth' to use it")
    return io, src, d


@register("mlaa", inputs=("image",), optional_inputs=("depth",), reads_half=("image",))
def mlaa(
    image,
    threshold: float = 16,
    edges: Literal["color", "luma", "depth"] = "color",
    depth=None,
    show_edges: bool = False,
    max_search: int = DEFAULT_MAX_SEARCH,
    refine: bool = True,
    depth_threshold: float = 0.1,
    vertical: Literal["transpose", "direct", "explicit"] = "transpose",
    mode: Literal["fit", "article"] = "fit",
    colorspace: str | None = None,
    device: Device | None = None,
):
    """Morphological antialiasing (Reshetov 2009; Intel's CPU MLAA article).

    Finds discontinuities between neighbouring pixels, recognises the L, Z and U shapes
    they form, and blends each pixel on a silhouette with its neighbour across it by
    the area the reconstructed silhouette line cuts off.

    ``mode="fit"`` (the default) adds what the article lacks: runs split at X junctions
    whose one-pixel-thick diagonal is followed as a line (thin lines and 45 degree
    staircases), sharp corners where a crossing edge goes on past a step (on-grid
    geometry and text stay exact; staircases with two-pixel risers are not corners), staircase lines fitted through up to four
    step midpoints, and one blending direction per pixel. ``mode="article"`` is the article's
    algorithm as it was first implemented here.

    Parameters
    ----------
    image
        ``H x W`` or ``H x W x C`` (C = 1..4) numpy array or :class:`DeviceImage`:
        uint8 (0-255), uint16 (0-65535, run as float on 0-1), float16 (read and written
        as half by the kernels) or float32. Float data is blended on its own scale and
        never clipped.
    threshold
        Discontinuity threshold on the 0-255 display scale (the article's 16). uint8:
        a discontinuity where some RGB component (``edges="color"``) or the BT.601
        luma (``"luma"``) differs by at least ``threshold``. float: values are taken as
        displayed with 1.0 = 255, i.e. a difference ``d`` counts as ``255 * d`` (no
        clipping, no transfer curve: 16 means a difference of 16/255 = 0.063 in the
        stored values, whatever their encoding).
        With a known colour space (``colorspace``, or ``oiio:ColorSpace`` in the
        image's ``.meta``) edges are found on the display-referred 8-bit image instead
        (through OpenColorIO to sRGB, clipped), so 16 means 16/255 on the display
        whatever the encoding: on scene-linear data an edge from 0.01 to 0.05 is found,
        one from 5.0 to 5.1 (both white on the display) is not. Blending stays on the
        input's values (linear for linear data).
    edges
        ``"color"``, ``"luma"`` or ``"depth"`` (discontinuities from ``depth``).
    depth
        ``H x W`` float32 depth for ``edges="depth"``; 0, inf and NaN are background.
    show_edges
        Return the article's "show found edges" image instead: green where a
        horizontal discontinuity (with the pixel below) was found, blue for vertical
        (with the pixel to the right), red for both, the pixel unchanged elsewhere.
        Single-channel images come back as RGB.
    max_search
        Maximum search length in pixels: a pixel sees the ends of its edge line at most
        this far away; longer lines look straight to it (default 64, enough for edges
        down to about 1 degree).
    refine
        The article's stitching refinement: each step's connection point moves by how
        much of its own line's colour the pixel at the stitch holds, so steps that are
        already soft (antialiased input) are not blurred again. No effect on binary
        (aliased) steps; on 3x3-supersampled shapes it keeps 2.3 dB more PSNR.
    depth_threshold
        Relative depth difference that makes a discontinuity (``edges="depth"``).
    mode
        ``"fit"`` or ``"article"`` (see above); both have numpy references in
        :mod:`gpgpu_fx.reference.mlaa`.
    colorspace
        The input's colour space (an OpenColorIO name such as ``"lin_rec709"``,
        ``"ACEScg"``, ``"sRGB"``); by default ``oiio:ColorSpace`` from the image's
        ``.meta``; None there too: values are taken as displayed (see ``threshold``).
    vertical
        ``"transpose"`` (the article's optimisation: the horizontal code on the
        transposed flags, results written at their transposed-back positions),
        ``"explicit"`` (the same, through a transposed weight plane and a separate
        transpose back) or ``"direct"`` (the same code walking columns in place). The
        results are bit-identical; the tests check it.
    device
        Device for numpy input (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        Same shape, kind and dtype as ``image``.
    """
    _check(threshold, edges, max_search, vertical, depth_threshold, mode)
    cs = colorspace or colorspace_of(image)
    if np.dtype(getattr(image, "dtype", np.float32)) == np.uint16:  # its tag is lost on the way
        return _via_float(image, threshold=threshold, edges=edges, depth=depth, show_edges=show_edges,
                          max_search=max_search, refine=refine, depth_threshold=depth_threshold,
                          vertical=vertical, mode=mode, colorspace=cs, device=device)
    io, src, d = _prepare(image, depth, edges, device)
    dev = io.device
    pix = _pix_kind(src)
    h, w, ch = src.height, src.width, src.channels
    opts = _options(pix, ch, edges, mode)
    if show_edges and ch < 3:
        return _show_gray(io, src, d, threshold, edges, depth_threshold)
    det = None
    if cs is not None and edges != "depth":
        det = io.input(display_referred(src.to_numpy(), cs), "display-referred image")
    pl = _passes(src, d, threshold, edges, max_search, refine, depth_threshold, vertical,
                 weights=not show_edges, mode=mode, det=det)
    if det is not None:
        pl.temps.append(det)
    out = io.output(src.shape, src.dtype)
    loc = (_local(dev),)
    if show_edges:
        k = dev.kernel("mlaa.cl", "mlaa_show", opts)
        dev.launch(k, (h,), loc, src.buffer, out.buffer, pl.fl.buffer, np.int32(w), np.int32(h),
                   label="mlaa show edges")
    else:
        k = dev.kernel("mlaa.cl", "mlaa_blend", opts)
        dev.launch(k, (h,), loc, src.buffer, out.buffer, pl.wts.buffer, np.int32(w), np.int32(h),
                   label="mlaa blend")
    pl.release()
    return io.result(out)


def _via_float(image, **kw):
    """uint16 images: run on float32 0-1 (the 0-255 threshold means the same), back to uint16."""
    dev_in = isinstance(image, DeviceImage)
    arr = image.to_numpy() if dev_in else np.asarray(image)
    out = np.asarray(mlaa(arr.astype(np.float32) / 65535.0, **kw))
    res = np.clip(np.round(out * 65535.0), 0, 65535).astype(np.uint16)
    return DeviceImage.from_numpy(res, image.device, zero_copy=False) if dev_in else res


def _show_gray(io: EffectIO, src: DeviceImage, d, threshold, edges, depth_threshold):
    """show_edges for 1-2 channel images: gray (and alpha) widened to RGB(A) first."""
    arr = src.to_numpy()
    arr = arr[..., None] if arr.ndim == 2 else arr
    rgb = np.concatenate([arr[..., :1]] * 3 + ([arr[..., 1:2]] if arr.shape[2] == 2 else []), axis=2)
    res = mlaa(np.ascontiguousarray(rgb), threshold, edges, d,
               show_edges=True, depth_threshold=depth_threshold, device=io.device)
    if not io.numpy_in:
        return DeviceImage.from_numpy(res, io.device, zero_copy=False)
    return res


def planes(image, threshold: float = 16, edges: str = "color", depth=None,
           max_search: int = DEFAULT_MAX_SEARCH, refine: bool = True, depth_threshold: float = 0.1,
           vertical: str = "transpose", mode: str = "fit", device: Device | None = None) -> dict[str, np.ndarray]:
    """The intermediate planes as numpy (for tests and debugging).

    Returns
    -------
    dict
        ``flags`` (bit 0: differs from the pixel below, bit 1: from the right one) and
        the blend weights in 1/255 ``wd``, ``wu``, ``wr``, ``wl`` (share taken from the
        pixel below, above, right, left), each ``H x W`` uint8 (for mode "fit", before
        the blending pass picks one direction per pixel).
    """
    _check(threshold, edges, max_search, vertical, depth_threshold, mode)
    io, src, d = _prepare(image, depth, edges, device)
    p = _passes(src, d, threshold, edges, max_search, refine, depth_threshold, vertical, mode=mode)
    wts = p.wts.to_numpy()
    out = {"flags": p.fl.to_numpy().copy(), "luma": p.lu.to_numpy().copy()}
    for j, name in enumerate(("wd", "wu", "wr", "wl")):
        out[name] = wts[..., j].copy()
    p.release()
    return out


def transpose_flags(flags: np.ndarray, device: Device | None = None) -> np.ndarray:
    """Transpose a flag plane (uint8, bit 0 H, bit 1 V) on the device with the H and V
    bits exchanged: the flag plane of the transposed image, what the vertical pass reads."""
    io = EffectIO(np.ascontiguousarray(flags, np.uint8), device)
    src = io.image
    dev = io.device
    h, w = src.height, src.width
    out = io.output((w, h), np.uint8)
    k = dev.kernel("mlaa.cl", "mlaa_transpose", _options(0, 4, "color"))
    dev.launch(k, _tiles(h), (_local(dev),), src.buffer, out.buffer, np.int32(w), np.int32(h),
               label="mlaa transpose")
    return io.result(out)
