"""Colour spaces: what an image says it is, and its display-referred view.

EXR data is scene-linear; thresholds meant for what a person sees (MLAA's 16/255) apply to
display-referred values. OpenColorIO, inside the OpenImageIO wheel, converts between them.
Plain numpy and OpenImageIO: the effects and the numpy references both use it.
"""

from __future__ import annotations

import numpy as np

from .errors import UsageError

DISPLAY = "sRGB"  # the display encoding edges are found on when the input's colour space is known


def colorspace_of(image) -> str | None:
    """The ``oiio:ColorSpace`` an image carries in ``.meta`` (an :class:`~gpgpu_fx.io.Image`
    from :func:`~gpgpu_fx.read_image`, or a DeviceImage uploaded from one), None when untagged."""
    return getattr(getattr(image, "meta", None), "colorspace", None)


def display_referred(arr: np.ndarray, colorspace: str) -> np.ndarray:
    """8-bit display-referred RGB of ``arr`` in ``colorspace``, through OpenColorIO (the
    config inside OpenImageIO) to sRGB, clipped to the display's 0-1: what a person sees,
    where the 0-255 threshold applies."""
    import OpenImageIO as oiio

    a = np.asarray(arr)
    a = a[..., None] if a.ndim == 2 else a
    rgb = a[..., :3] if a.shape[2] >= 3 else np.repeat(a[..., :1], 3, axis=2)
    f = rgb.astype(np.float32) / (255.0 if a.dtype == np.uint8 else 1.0)
    cfg = oiio.ColorConfig()
    if not cfg.equivalent(colorspace, DISPLAY):
        buf = oiio.ImageBufAlgo.colorconvert(oiio.ImageBuf(np.ascontiguousarray(f)), colorspace, DISPLAY)
        if buf.has_error:
            names = ", ".join(cfg.getColorSpaceNames()[:8])
            raise UsageError(f"mlaa: unknown colour space {colorspace!r} ({buf.geterror().strip()}); "
                             f"give one of the OCIO config's, e.g. {names}, ...")
        f = buf.get_pixels(oiio.FLOAT).reshape(f.shape)
    f = np.nan_to_num(f, nan=0.0, posinf=1.0, neginf=0.0)
    return np.ascontiguousarray(np.clip(f * 255.0 + 0.5, 0, 255).astype(np.uint8))
