"""gpgpu_fx: OpenCL image processing and post-effects on PoCL or any OpenCL device.

Public names are imported lazily so that ``import gpgpu_fx`` is cheap and never builds
an OpenCL program.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "grayscale": "gpgpu_fx.effects.grayscale",
    "mlaa": "gpgpu_fx.effects.mlaa",
    "ssao": "gpgpu_fx.effects.ssao",
    "composite_ao": "gpgpu_fx.effects.gbuffer",
    "position_from_depth": "gpgpu_fx.effects.gbuffer",
    "normals_from_position": "gpgpu_fx.effects.gbuffer",
    "cellular": "gpgpu_fx.effects.cellular",
    "cellular_points": "gpgpu_fx.effects.cellular",
    "cellular_at": "gpgpu_fx.effects.cellular",
    "improved_noise": "gpgpu_fx.effects.noise",
    "perlin": "gpgpu_fx.effects.noise",
    "DynamicNoise": "gpgpu_fx.effects.noise",
    "dynamic_noise": "gpgpu_fx.effects.noise",
    "improved_noise_slice": "gpgpu_fx.effects.noise",
    "noise": "gpgpu_fx.effects.procedural",
    "Noise": "gpgpu_fx.effects.procedural",
    "bounds": "gpgpu_fx.effects.bounds",
    "minmax": "gpgpu_fx.effects.bounds",
    "read_image": "gpgpu_fx.io",
    "write_image": "gpgpu_fx.io",
    "image_info": "gpgpu_fx.io",
    "Image": "gpgpu_fx.io",
    "Pipeline": "gpgpu_fx.pipeline",
    "DeviceImage": "gpgpu_fx.image",
    "Device": "gpgpu_fx.runtime",
    "get_device": "gpgpu_fx.runtime",
    "set_default_device": "gpgpu_fx.runtime",
    "list_devices": "gpgpu_fx.runtime",
    "GpgpuFxError": "gpgpu_fx.errors",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'gpgpu_fx' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
