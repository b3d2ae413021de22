"""G-buffer helpers around SSAO: view-space positions from a depth channel
(:func:`position_from_depth`), normals from positions (:func:`normals_from_position`),
and the composite of a colour with an AO channel (:func:`composite_ao`). Kernels:
``clkernels/gbuffer.cl``.

View space: camera at the origin looking down +z, x right, y down (row index).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import UsageError
from ..image import DeviceImage, EffectIO
from ..registry import register
from ..runtime import Device
from .camera import focal_from_fov

LOCAL = (16, 4)  # fixed 2D tile (docs/pocl.md#local-size)


def float32_input(img):
    """A DeviceImage as it is, anything else as a C-contiguous float32 array."""
    return img if isinstance(img, DeviceImage) else np.ascontiguousarray(np.asarray(img, np.float32))


def check_float(img: DeviceImage, name: str, min_ch: int, effect: str = "ssao") -> None:
    """One-line errors for a device input that is not float32 or has too few channels."""
    if img.dtype != np.float32:
        raise UsageError(f"{effect}: {name} must be float32, got {img.dtype}")
    if img.channels < min_ch:
        raise UsageError(f"{effect}: {name} needs at least {min_ch} channels, got {img.channels}")


@register("composite_ao", inputs=("color", "ao"))
def composite_ao(color, ao, device: Device | None = None):
    """The article's composite: colour (ambient) times ``ao``, as a compositor multiplies
    a renderer's AO pass; alpha kept.

    Parameters
    ----------
    color
        H x W x C float image (C >= 3; numpy is converted to float32, 8-bit to 0-1) or a
        float32 DeviceImage.
    ao
        H x W ambient occlusion from :func:`gpgpu_fx.ssao` (1 = open, 0 = occluded), or a
        renderer's AO pass.
    device
        Device for numpy input.

    Returns
    -------
    numpy.ndarray or DeviceImage
        float32, same shape as ``color``.
    """
    if not isinstance(color, DeviceImage):
        c = np.asarray(color)
        if c.dtype == np.uint8:
            c = c.astype(np.float32) / 255.0
        elif c.dtype == np.uint16:
            c = c.astype(np.float32) / 65535.0
        color = np.ascontiguousarray(c, dtype=np.float32)
    io = EffectIO(color, device, "color")
    col = io.image
    if col.dtype != np.float32:
        raise UsageError(f"composite_ao: color must be float32 on the device, got {col.dtype}")
    a = io.input(float32_input(ao), "ao")
    if a.shape[:2] != col.shape[:2] or a.channels != 1:
        raise UsageError(f"composite_ao: ao must be H x W matching color, got {a.shape}")
    dev = io.device
    out = io.output(col.shape, np.float32)
    n = col.height * col.width
    k = dev.kernel("gbuffer.cl", "composite_ao")
    dev.launch(k, (n,), (64,), col.buffer, a.buffer, np.int32(n), np.int32(col.channels),
               out.buffer, label="composite_ao")
    return io.result(out)


@register("position_from_depth", inputs=("depth",), outputs=("position",))
def position_from_depth(
    depth,
    fov_y: float = 45.0,
    radial: bool = False,
    convention: Literal["+z", "-z"] = "+z",
    device: Device | None = None,
):
    """View-space positions from a depth channel (pinhole camera, square pixels,
    principal point at the image centre).

    Parameters
    ----------
    depth
        H x W float depth (numpy or DeviceImage).
    fov_y
        Vertical field of view in degrees.
    radial
        False: depth is planar (the z coordinate, e.g. EXR ``Z`` from most renderers);
        True: depth is the distance from the camera along the pixel's ray.
    convention
        ``"+z"``: depth grows away from the camera (this package's view space). ``"-z"``:
        the values are view-space z of a renderer looking down -z (OpenGL), negative in
        front of the camera; they are negated.
    device
        Device for numpy input.

    Returns
    -------
    numpy.ndarray or DeviceImage
        H x W x 3 float32 view-space positions (camera looking down +z, y down);
        background depth keeps its z (0, inf, NaN) so :func:`gpgpu_fx.ssao` treats it as
        sky.
    """
    if convention not in ("+z", "-z"):
        raise UsageError(f"position_from_depth: convention must be '+z' or '-z', got {convention!r}")
    if not isinstance(depth, DeviceImage):
        depth = np.ascontiguousarray(np.asarray(depth, np.float32))
        if depth.ndim == 3 and depth.shape[2] == 1:
            depth = depth[..., 0]
    io = EffectIO(depth, device, "depth")
    d = io.image
    if d.channels != 1 or d.dtype != np.float32:
        raise UsageError(f"position_from_depth: depth must be H x W float32, got {d.shape} {d.dtype}")
    h, w = d.height, d.width
    f = focal_from_fov(float(fov_y), h)
    dev = io.device
    out = io.output((h, w, 3), np.float32)
    k = dev.kernel("gbuffer.cl", "position_from_depth")
    dev.launch(k, (w, h), LOCAL, d.buffer, np.int32(w), np.int32(h), np.float32(f), np.float32(f),
               np.float32(w / 2), np.float32(h / 2), np.int32(bool(radial)),
               np.float32(-1.0 if convention == "-z" else 1.0), out.buffer, label="position_from_depth")
    return io.result(out)


@register("normals_from_position", inputs=("position",), outputs=("normal",))
def normals_from_position(position, device: Device | None = None):
    """Unit normals from view-space positions (one-sided differences on the side with the
    smaller depth change, so depth edges keep their normals; facing the camera).

    Parameters
    ----------
    position
        H x W x 3 float32 view-space positions.
    device
        Device for numpy input.

    Returns
    -------
    numpy.ndarray or DeviceImage
        H x W x 3 float32 normals; (0, 0, 0) on background.
    """
    io = EffectIO(float32_input(position), device, "position")
    p = io.image
    check_float(p, "position", 3, "normals_from_position")
    h, w = p.height, p.width
    dev = io.device
    out = io.output((h, w, 3), np.float32)
    k = dev.kernel("gbuffer.cl", "normals_from_position")
    dev.launch(k, (w, h), LOCAL, p.buffer, np.int32(p.channels), np.int32(w), np.int32(h),
               out.buffer, label="normals_from_position")
    return io.result(out)
