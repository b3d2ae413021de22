"""What another OpenCL platform would build and run, checked on PoCL.

No GPU is available to the project's CI, so this builds every effect's programs without
``-DGFX_POCL`` (the portable OpenCL C a GPU driver compiles: no clang builtins) and, in a
second pass, also with the GPU work layout (one element per work-item, local size 64,
no host-pointer buffers), and requires the same bits as the PoCL path. Every registered
effect's default call is checked so in tests/test_contract.py; the cases here are the other
build variants and the functions that are not pipeline effects.
"""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.runtime import Device
from gpgpu_fx.scenes import gbuffer

RNG = np.random.default_rng(0)
IMG = RNG.integers(0, 256, (60, 90, 4), dtype=np.uint8)
PTS = RNG.random((1000, 3), dtype=np.float32)
SCENE = gbuffer.box(160, 120)
XYZ = (np.linspace(0, 50, 1000), np.linspace(3, 7, 1000), np.linspace(-5, 9, 1000))

CASES = {
    "grayscale rec709 f32": lambda d: gpgpu_fx.grayscale(IMG.astype(np.float32) / 255, "rec709", device=d),
    "mlaa f32 luma": lambda d: gpgpu_fx.mlaa(IMG.astype(np.float32) / 255, edges="luma", device=d),
    "ssao blur half-res": lambda d: gpgpu_fx.ssao(SCENE.position, SCENE.normal, blur=2, half_res=True, device=d),
    "cellular f2-f1": lambda d: gpgpu_fx.cellular((64, 64), 4, "f2-f1", device=d),
    "cellular manhattan 3x3": lambda d: gpgpu_fx.cellular((64, 64), 4, metric="manhattan", search="3x3", device=d),
    "perlin fbm": lambda d: gpgpu_fx.perlin((64, 64), 16, octaves=3, device=d),
    "improved noise double": lambda d: gpgpu_fx.improved_noise(*XYZ, device=d),
    "improved noise float": lambda d: gpgpu_fx.improved_noise(*XYZ, precision="float", device=d),
    "bounds": lambda d: np.array(gpgpu_fx.bounds(PTS, device=d)),
    "minmax": lambda d: np.array(gpgpu_fx.minmax(IMG, device=d)),
}


@pytest.fixture(scope="module", params=["portable source", "portable source + GPU layout"])
def other_platform(request) -> Device:
    dev = Device()
    dev.is_pocl = False  # no -DGFX_POCL: the code paths other drivers compile
    if "GPU" in request.param:
        dev.is_cpu = False  # one element per work-item, local size 64, no host pointers
    return dev


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_bits_as_pocl_path(case, other_platform):
    fn = CASES[case]
    a = np.asarray(fn(None))
    b = np.asarray(fn(other_platform))
    assert a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True)
