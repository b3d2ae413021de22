"""The contract every registered effect keeps, checked over ``registry.all_effects()``: a
new effect gets these checks by registering (in the spirit of kornia's ``BaseTester``).

- numpy in gives numpy out; a DeviceImage in (float32 or half) gives a DeviceImage out
  with the numpy call's values, and no pixel moves to the host on the way (downloads
  counted); a generator does the same with ``to_device``;
- the same call is bit-identical across runs and across work layouts (PoCL's, and the
  portable source with the GPU layout: one element per work-item, local size 64);
- a parameter of the wrong type is a UsageError that names it;
- pixel types: half in gives half out, equal to the float32 result of the same values
  rounded to half; float32 in gives float32 out; uint8 is taken where documented (below:
  8-bit colour, or G-buffer channels taken as numbers) and refused with a UsageError
  elsewhere.

Inputs come from the image parameters' names (``image``, ``color``, ``ao``, ``position``,
``normal``, ``depth``); a required parameter without a default needs an entry in EXAMPLES.
"""

from __future__ import annotations

import inspect
import typing

import numpy as np
import pytest

from gpgpu_fx import registry
from gpgpu_fx.errors import UsageError
from gpgpu_fx.image import DeviceImage
from gpgpu_fx.runtime import Device, get_device
from gpgpu_fx.scenes import gbuffer

EFFECTS = sorted(registry.all_effects())
EXAMPLES = {"shape": (24, 40), "cells": 4, "scale": 8.0}
# what uint8 input gives, as each effect documents it (every other effect refuses it): 8-bit
# colour stays 8-bit or is read as 0-1; 8-bit G-buffer channels are taken as the numbers they
# hold (an 8-bit depth map), so the float32 call on the same numbers gives the same result
UINT8_OUT = {"grayscale": np.uint8, "mlaa": np.uint8, "composite_ao": np.float32}
UINT8_AS_NUMBERS = {"ssao", "position_from_depth", "normals_from_position"}
H, W = 36, 48


def _scene():
    return gbuffer.sphere_on_plane(W, H)


def _inputs(spec, dtype=np.float32) -> dict[str, np.ndarray]:
    """Valid numpy inputs for every required image parameter of ``spec``."""
    yy, xx = np.mgrid[0:H, 0:W]
    disc = ((xx - 20.3) ** 2 + (yy - 17.6) ** 2 < 11.2 ** 2).astype(np.float32)
    bar = ((xx > 30) & (xx < 41) & (yy > 5)).astype(np.float32)
    sc = _scene()
    pos = np.nan_to_num(sc.position).astype(np.float32)
    make = {
        "image": lambda: np.dstack([0.1 + 0.8 * disc, 0.2 + 0.7 * bar, 0.9 - 0.8 * disc * bar,
                                    np.ones_like(disc)]),
        "color": lambda: np.dstack([0.2 + 0.6 * disc, 0.5 + 0.3 * bar, 0.4 * np.ones_like(disc)]),
        "ao": lambda: 0.3 + 0.7 * disc,
        "position": lambda: pos,
        "normal": lambda: np.nan_to_num(sc.normal).astype(np.float32),
        "depth": lambda: pos[..., 2].copy(),
    }
    out = {}
    for name in spec.inputs:
        assert name in make, f"effect {spec.name}: no example input for {name!r}; add one to _inputs"
        a = np.ascontiguousarray(make[name](), dtype=np.float32)
        out[name] = (np.round(np.clip(a, 0, 1) * 255).astype(np.uint8) if dtype == np.uint8
                     else a.astype(dtype))
    return out


def _required(spec) -> dict:
    kw = {}
    for name, p in spec.params.items():
        if p.default is inspect.Parameter.empty:
            assert name in EXAMPLES, f"effect {spec.name}: add an example value for {name!r} to EXAMPLES"
            kw[name] = EXAMPLES[name]
    return kw


def _call(name: str, inputs: dict, device: Device | None = None, **kw):
    spec = registry.get(name)
    args = [inputs[k] for k in spec.inputs]
    extra = dict(_required(spec), **kw)
    if device is not None:
        extra["device"] = device
    return spec.func(*args, **extra)


def _outputs(res) -> tuple:
    return res if isinstance(res, tuple) else (res,)


@pytest.mark.parametrize("name", EFFECTS)
def test_numpy_in_numpy_out(name):
    spec = registry.get(name)
    outs = _outputs(_call(name, _inputs(spec)))
    assert len(outs) == len(spec.outputs)
    for o in outs:
        assert isinstance(o, np.ndarray) and o.ndim in (2, 3) and o.shape[:2] == (
            EXAMPLES["shape"] if not spec.inputs else (H, W))
        assert np.isfinite(o.astype(np.float64)).all()


DEVICE_CASES = [(n, np.float32) for n in EFFECTS] + [(n, np.float16) for n in EFFECTS
                                                      if registry.get(n).inputs]


@pytest.mark.parametrize("name,dtype", DEVICE_CASES,
                         ids=[f"{n}-{np.dtype(t).name}" for n, t in DEVICE_CASES])
def test_device_in_device_out_without_downloads(name, dtype, downloads):
    spec = registry.get(name)
    dev = get_device()
    host = _inputs(spec, dtype)
    want = _outputs(_call(name, host))
    if spec.inputs:
        ins = {k: DeviceImage.from_numpy(v, dev, zero_copy=False) for k, v in host.items()}
        kw = {}
    else:
        assert "to_device" in spec.params, f"generator {name} needs a to_device parameter"
        ins, kw = {}, {"to_device": True}
    dev.finish()
    downloads.clear()
    outs = _outputs(_call(name, ins, **kw))
    dev.finish()
    assert downloads == [], f"{name} moved data to the host: {downloads}"
    for o, w in zip(outs, want):
        assert isinstance(o, DeviceImage)
        np.testing.assert_array_equal(o.to_numpy(), w)  # one code path for both


@pytest.fixture(scope="module")
def gpu_layout() -> Device:
    dev = Device()
    dev.is_pocl = False  # the portable source other drivers compile (no clang builtins)
    dev.is_cpu = False   # one element per work-item, local size 64, no host pointers
    return dev


@pytest.mark.parametrize("name", EFFECTS)
def test_bit_identical_across_runs_and_layouts(name, gpu_layout):
    spec = registry.get(name)
    host = _inputs(spec)
    a = _outputs(_call(name, host))
    b = _outputs(_call(name, host))
    c = _outputs(_call(name, host, device=gpu_layout))
    for x, y, z in zip(a, b, c):
        assert np.array_equal(x, y, equal_nan=True), f"{name}: two runs differ"
        assert np.array_equal(x, z, equal_nan=True), f"{name}: the GPU layout gives other bits"


def _wrong_value(tp):
    """A value of the wrong type for annotation ``tp`` (None when any value passes)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Literal:
        return "no-such-choice" if all(isinstance(a, str) for a in args) else object()
    if origin in (typing.Union, __import__("types").UnionType):
        kinds = [a for a in args if a is not type(None)]
        if all(a in (int, float) for a in kinds):
            return "x"
        if all(a is str for a in kinds):
            return 12345
        return None
    if tp in (int, float):
        return "x"
    if tp is bool:
        return "yes"
    if tp is str:
        return 12345
    if origin in (tuple, list):
        return "x"
    return None


@pytest.mark.parametrize("name", EFFECTS)
def test_bad_parameters_are_usage_errors_naming_them(name):
    spec = registry.get(name)
    host = _inputs(spec)
    checked = 0
    for param in spec.params:
        bad = _wrong_value(spec.param_type(param))
        if bad is None:
            continue
        with pytest.raises(UsageError) as err:
            _call(name, host, **{param: bad})
        assert param in str(err.value), f"{name}({param}={bad!r}): {err.value}"
        checked += 1
    assert checked or not spec.params


@pytest.mark.parametrize("name", [n for n in EFFECTS if registry.get(n).inputs])
def test_pixel_types(name):
    spec = registry.get(name)
    f32 = _inputs(spec)
    half = {k: v.astype(np.float16) for k, v in f32.items()}
    got = _outputs(_call(name, half))
    want = _outputs(_call(name, {k: v.astype(np.float32) for k, v in half.items()}))
    for g, w in zip(got, want):
        assert w.dtype == np.float32, f"{name}: float32 in gave {w.dtype}"
        assert g.dtype == np.float16, f"{name}: half in gave {g.dtype}"
        np.testing.assert_array_equal(g, w.astype(np.float16))
    u8 = _inputs(spec, np.uint8)
    if name in UINT8_OUT:
        for o in _outputs(_call(name, u8)):
            assert o.dtype == UINT8_OUT[name]
    elif name in UINT8_AS_NUMBERS:
        as_f32 = _outputs(_call(name, {k: v.astype(np.float32) for k, v in u8.items()}))
        for o, w in zip(_outputs(_call(name, u8)), as_f32):
            np.testing.assert_array_equal(o, w)
    else:
        with pytest.raises(UsageError, match="uint8"):
            _call(name, u8)
