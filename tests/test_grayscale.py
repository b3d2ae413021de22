"""Grayscale kernels against the float64 numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

import gpgpu_fx
from gpgpu_fx.reference.grayscale import grayscale as ref_grayscale

METHODS = ["seed", "rec709", "rec601"]


def _random(dtype, shape, rng):
    if dtype == np.uint8:
        return rng.integers(0, 256, shape, dtype=np.uint8)
    if dtype == np.uint16:
        return rng.integers(0, 65536, shape, dtype=np.uint16)
    # scene-linear float data goes past 1.0 and must not be clipped
    return (rng.random(shape) * 4.0).astype(dtype)


def _check(out, ref, dtype):
    assert out.dtype == ref.dtype and out.shape == ref.shape
    if dtype in (np.uint8, np.uint16):
        assert np.abs(out.astype(np.int64) - ref.astype(np.int64)).max() <= 1
    elif dtype == np.float16:
        # one half-precision ulp: the kernel rounds a float32 result, the reference a float64 one
        ulp = np.spacing(np.abs(ref.astype(np.float16))).astype(np.float64)
        assert (np.abs(out.astype(np.float64) - ref.astype(np.float64)) <= ulp).all()
    else:
        rel = np.abs(out.astype(np.float64) - ref) / np.maximum(np.abs(ref), 1e-30)
        assert rel.max() <= 1e-6


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float16, np.float32])
@pytest.mark.parametrize("channels", [3, 4])
def test_random_images_match_reference(method, dtype, channels):
    rng = np.random.default_rng(channels * 7 + len(method))
    img = _random(dtype, (61, 97, channels), rng)  # odd sizes exercise the guards
    _check(gpgpu_fx.grayscale(img, method), ref_grayscale(img, method), dtype)


@pytest.mark.parametrize("dtype", [np.uint8, np.float16, np.float32])
def test_keep_channels_keeps_alpha(dtype):
    rng = np.random.default_rng(3)
    img = _random(dtype, (33, 40, 4), rng)
    out = gpgpu_fx.grayscale(img, "rec601", keep_channels=True)
    ref = ref_grayscale(img, "rec601", keep_channels=True)
    _check(out, ref, dtype)
    assert np.array_equal(out[..., 3], img[..., 3])
    assert np.array_equal(out[..., 0], out[..., 1]) and np.array_equal(out[..., 1], out[..., 2])


def test_exhaustive_primaries_and_grays_u8():
    """Every 8-bit level of each primary and of gray, all methods."""
    v = np.arange(256, dtype=np.uint8)
    img = np.zeros((4, 256, 4), np.uint8)
    img[0, :, 0] = v
    img[1, :, 1] = v
    img[2, :, 2] = v
    img[3, :, :3] = v[:, None]
    for m in METHODS:
        out = gpgpu_fx.grayscale(img, m)
        assert np.abs(out.astype(int) - ref_grayscale(img, m).astype(int)).max() <= 1
        # weights sum to one: gray in, the same gray out
        assert np.abs(out[3].astype(int) - v.astype(int)).max() <= 1


def test_seed_formula_known_value():
    # pure green 255: sqrt(0.691) * 255 = 211.97 -> 212
    out = gpgpu_fx.grayscale(np.array([[[0, 255, 0]]], np.uint8), "seed")
    assert out[0, 0] == 212


def test_float_not_clipped():
    img = np.full((2, 3, 3), 8.0, np.float32)
    out = gpgpu_fx.grayscale(img, "rec709")
    assert np.allclose(out, 8.0, rtol=1e-6)




def test_bad_input_is_a_usage_error():
    with pytest.raises(gpgpu_fx.GpgpuFxError):
        gpgpu_fx.grayscale(np.zeros((4, 4, 3), np.uint8), method="nope")
    with pytest.raises(gpgpu_fx.GpgpuFxError):
        gpgpu_fx.grayscale(np.zeros((4, 4, 2), np.uint8))
    with pytest.raises(gpgpu_fx.GpgpuFxError):
        gpgpu_fx.grayscale(np.zeros((4, 4, 3), np.int32))


def test_real_files(exr_images):
    for rel in ["ScanLines/Desk.exr", "DisplayWindow/t03.exr"]:
        img = gpgpu_fx.read_image(exr_images / rel, "R,G,B")
        assert img.dtype == np.float16
        for m in METHODS:
            _check(gpgpu_fx.grayscale(img, m), ref_grayscale(np.asarray(img), m), np.float16)


def test_nan_inf_file_propagates(exr_images):
    img = gpgpu_fx.read_image(exr_images / "TestImages/BrightRingsNanInf.exr")
    out = gpgpu_fx.grayscale(img, "rec709").astype(np.float64)
    ref = ref_grayscale(np.asarray(img), "rec709").astype(np.float64)
    assert np.array_equal(np.isnan(out), np.isnan(ref))
    fin = np.isfinite(ref)
    assert np.array_equal(np.isinf(out), np.isinf(ref))
    ulp = np.spacing(np.abs(ref[fin]).astype(np.float16)).astype(np.float64)
    assert (np.abs(out[fin] - ref[fin]) <= ulp).all()
