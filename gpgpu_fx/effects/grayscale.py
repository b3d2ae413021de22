"""Grayscale conversion (the seed article's first kernel), on buffers."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import UsageError
from ..image import EffectIO
from ..registry import register
from ..runtime import Device, chunk_grid

METHODS = {"seed": 0, "rec709": 1, "rec601": 2}
_FLOAT_TYPES = {
    np.dtype(np.float32): "-DINTYPE=1",
    np.dtype(np.uint16): "-DINTYPE=1 -DINTYPE_U16=1",
    np.dtype(np.float16): "-DINTYPE=1 -DINTYPE_HALF=1",
}


@register("grayscale", pointwise=True, reads_half=True)
def grayscale(
    image,
    method: Literal["seed", "rec709", "rec601", "auto"] = "seed",
    keep_channels: bool = False,
    device: Device | None = None,
):
    """Convert an RGB or RGBA image to luminance.

    Parameters
    ----------
    image
        ``H x W x 3`` or ``H x W x 4`` numpy array or :class:`DeviceImage`: uint8
        (0-255), uint16 (0-65535), float16 or float32 (natural scale, never clipped).
        A single-channel image is returned unchanged.
    method
        ``"seed"``: the article's sqrt(0.241 R² + 0.691 G² + 0.068 B²) on normalised
        values, a perceived-brightness formula for display-referred (sRGB-encoded) code
        values such as PNG and JPEG data. On scene-linear data (EXR) it is a weighted
        root-mean-square of the linear values: brighter than luminance wherever the
        channels differ, and not linear in the light (doubling the light doubles it only
        for gray pixels). ``"rec709"`` / ``"rec601"``: BT.709 / BT.601 weights as a linear
        combination; ``"rec709"`` on linear Rec.709 data is relative luminance Y.
        ``"auto"``: ``"rec709"`` for scene-linear data, ``"seed"`` for display-referred
        data, by the image's colour space (:func:`gpgpu_fx.io.is_linear`: its
        ``oiio:ColorSpace`` tag or file type from ``.meta``; without ``.meta``, float
        data counts as linear and 8/16-bit data as display-referred).
    keep_channels
        False: an ``H x W`` result. True: the input's channel count, gray in R, G and B,
        any further channel (alpha) kept.
    device
        Device for numpy input (the default device when omitted).

    Returns
    -------
    numpy.ndarray or DeviceImage
        Same kind and dtype as ``image``.
    """
    if method == "auto":
        from ..image import _meta_of
        from ..io import is_linear

        method = "rec709" if is_linear(_meta_of(image), getattr(image, "dtype", None)) else "seed"
    if method not in METHODS:
        raise UsageError(f"unknown grayscale method {method!r}; choose one of {', '.join(METHODS)}, auto")
    io = EffectIO(image, device)
    src = io.image
    ch = src.channels
    if ch == 1:
        return image
    if ch < 3:
        raise UsageError(f"grayscale needs an RGB or RGBA image, got {ch} channels")
    dt = src.dtype
    if dt != np.uint8 and dt not in _FLOAT_TYPES:
        raise UsageError(f"grayscale supports uint8, uint16, float16 and float32, not {dt}")
    dev = io.device
    h, w = src.height, src.width
    n = h * w
    out_ch = ch if keep_channels else 1
    out = io.output((h, w) if out_ch == 1 else (h, w, out_ch), dt)
    opts = f"-DMETHOD={METHODS[method]}"
    gsz, lsz, chunk = chunk_grid(n, dev)
    if dt == np.uint8 and ch == 4:
        k = dev.kernel("grayscale.cl", "gray_rgba8", opts)
        dev.launch(k, gsz, lsz, src.buffer, out.buffer, out.buffer, np.int32(n),
                   np.int32(chunk), np.int32(out_ch))
    elif dt == np.uint8:
        k = dev.kernel("grayscale.cl", "gray_u8", opts)
        dev.launch(k, gsz, lsz, src.buffer, out.buffer, np.int32(n), np.int32(chunk),
                   np.int32(ch), np.int32(out_ch))
    else:
        k = dev.kernel("grayscale.cl", "gray_f", f"{opts} {_FLOAT_TYPES[dt]} -DCH={ch}")
        dev.launch(k, gsz, lsz, src.buffer, out.buffer, np.int32(n), np.int32(chunk),
                   np.int32(ch), np.int32(out_ch))
    return io.result(out)
